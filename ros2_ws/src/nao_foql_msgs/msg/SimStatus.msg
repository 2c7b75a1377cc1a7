# Published by nao_sim on /sim/status: evaluation data that a real robot does not have.
std_msgs/Header header
float64 sim_time               # seconds of simulated time since start
float64 real_time_factor       # sim time / wall time over the last second
uint32 collisions              # robot-obstacle contact events since start
float64 min_clearance          # smallest robot-obstacle surface distance seen so far [m]; inf: none within 1 m
bool commanded                 # false: no fresh /cmd_vel (watchdog), the robot stands
