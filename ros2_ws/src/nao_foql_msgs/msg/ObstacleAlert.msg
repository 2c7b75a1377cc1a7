# Published by obstacle_monitor on /foql/alert when the robot comes within the
# trigger distance of an obstacle (paper section 3.3: d_ro <= 0.35 m).
std_msgs/Header header                 # frame_id "map"; stamp of the scan that triggered
float64 d_ro                           # minimum robot-obstacle distance [m]
bool triggered                         # true: avoidance must start; false: all clear
uint32 beams_in_range                  # number of scan beams closer than the trigger distance
geometry_msgs/Pose robot_pose          # SLAM pose of the robot when the alert was raised (map frame)
geometry_msgs/Point[] obstacle_points  # laser returns near the robot, in the map frame [m]
