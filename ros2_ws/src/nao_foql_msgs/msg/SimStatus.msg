# Published by nao_sim on /sim/status: evaluation data that a real robot does not have.
std_msgs/Header header
float64 sim_time               # seconds of simulated time since start
float64 real_time_factor       # sim time / wall time over the last second
uint32 collisions              # robot-obstacle contact events since start that the robot moved into (all
                               # contacts with static obstacles; with a moving one while the robot closes on
                               # the contact or turns): the ones that count against the navigation
uint32 collisions_hit_standing # contact events since start of a moving obstacle with a robot that stood or gave
                               # way (true velocity toward the contact <= 0.02 m/s, turn rate <= 0.1 rad/s:
                               # nao_foql_sim/collisions.py)
float64 min_clearance          # smallest robot-obstacle surface distance seen so far [m]; inf: none within 1 m
float64 obstacle_clock_start   # sim time [s] at which the moving obstacles' clock started (the robot's first step;
                               # 0 with obstacle_clock sim_start); NaN before. Motion time = sim_time - this
bool commanded                 # false: no fresh /cmd_vel (watchdog), the robot stands
