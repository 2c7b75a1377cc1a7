# Published by fpi_controller on /fpi/error each control step: e = x_D - x_R (paper Eq. 9)
# expressed in the robot frame, and the commanded output.
std_msgs/Header header               # frame_id "base_link"
float64 longitudinal_error           # [m], along base_link x
float64 lateral_error                # [m], along base_link y
float64 heading_error                # [rad], wrapped to [-pi, pi]
float64 position_error               # Euclidean distance desired-actual [m]
geometry_msgs/Pose desired_pose      # map frame
geometry_msgs/Twist correction       # PI^alpha correction alone
geometry_msgs/Twist command          # feed-forward + correction, after saturation (what /cmd_vel carries)
bool goal_reached                   # the controller's belief: its pose estimate is at the goal
geometry_msgs/Point goal             # map frame: the goal this command leads to
