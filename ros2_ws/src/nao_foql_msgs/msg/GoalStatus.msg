# Published by foql_planner on /foql/goal_status (reliable, transient local, depth 1): what became
# of the latest goal on /goal_pose, and of the goal being pursued. The goal in force is always the
# one on /foql/goal.
uint8 ACCEPTED=1       # valid: now the goal on /foql/goal; every plan for the previous goal is cancelled
uint8 REJECTED=2       # invalid (reason says why): the previous goal, if any, stays in force
uint8 UNREACHABLE=3    # the goal in force cannot be reached (reason says why): the robot stands
std_msgs/Header header             # stamp: when this was decided; frame_id "map"
uint8 status
geometry_msgs/PoseStamped goal     # REJECTED: the goal as received; otherwise the goal in force, frame "map"
string reason
