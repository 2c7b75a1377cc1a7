# Published by safety_stop on /safety_stop/state when its decision changes and once a second:
# whether it lets the controller's command through to /cmd_vel.
std_msgs/Header header     # frame_id "base_link"
bool stopped               # true: the velocity that reaches the robot is zero
string reason              # "clear", "obstacle", "scan stale", "scan blind", "no command"
float32 closest_m          # nearest return inside the stop zone [m]; inf when there is none
uint32 points_in_zone      # returns inside the stop zone
float32 zone_length_m      # reach of the stop zone along the motion: stop distance + braking margin [m]
