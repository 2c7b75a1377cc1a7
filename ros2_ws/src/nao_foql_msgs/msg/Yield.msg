# Published by obstacle_monitor on /foql/yield for every scan it checks: whether the robot must stand
# and let something moving pass. Returns that moved into space the local map had seen free (a person's
# front as it walks on) and lie in the robot's way ahead make it yield; once they have passed, or have
# stood still long enough to be an obstacle to plan around, it walks on.
std_msgs/Header header        # frame_id "map"; stamp of the scan checked
bool yielding                 # true: the robot stands
uint32 points_in_way          # moved-in returns in the way ahead
float64 closest_m             # the nearest of them to the robot [m]; inf when there is none
string reason                 # why it yields; with yielding false and points_in_way > 0, why it walks on
                              # (out of a moving body's way: standing would leave it there); else empty
