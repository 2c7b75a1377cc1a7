# Published by foql_planner on /foql/stats after every planning request.
std_msgs/Header header          # frame_id "map"
string algorithm                # "traditional" | "optimized" | "foql"
bool success                    # false: no safe path; the robot is held
string message                  # why a plan failed, or warnings (start moved out of danger area, ...)
uint32 episodes                 # learning episodes run
uint32[] steps_per_episode      # tentative steps of each episode (paper Fig. 9b)
int32 episode_optimal           # first episode after which the greedy path was optimal and stayed so; -1 if never
uint32 path_steps               # steps of the returned greedy path
float64 planning_time_ms        # board build + learning + path extraction [ms]
uint32 seed                     # random seed used for action selection
