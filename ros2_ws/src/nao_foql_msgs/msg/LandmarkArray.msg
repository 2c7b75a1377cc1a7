# All landmarks of the current FastSLAM map, on /slam/landmarks.
std_msgs/Header header          # frame_id "map"
Landmark[] landmarks
