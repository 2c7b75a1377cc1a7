# nao_sim: the pybullet NAO simulator (docs/sim.md).
# "runtime": may be changed with set_parameters while the node runs; the rest is read-only.
nao_sim:
  ros__parameters:
    scenario: paper_two_obstacles  # a shipped scenario name or a YAML path
    seed: 0                        # motion noise and laser noise streams
    real_time_factor: 1.0          # runtime: sim time / wall time at most; 0 = as fast as possible
    control_rate_hz: 50.0          # walker step; a whole multiple of the 10 Hz scan
    motion_noise_q: -1.0           # Eq. 1 noise per 0.1 m of travel; < 0 = the scenario's value
    command_timeout_s: 0.5         # no /cmd_vel for this long (sim s) -> the robot stops
    gui: false                     # open the pybullet window (needs a display)
    model: primitive               # primitive (this package's URDF) | qibullet (if installed)
    obstacle_clock: first_motion   # moving obstacles' clock starts at the robot's first step | sim_start (sim time 0)
    # Lockstep: /clock never runs more than command_lead_s beyond the sim time of the last /cmd_vel.
    lockstep: true                 # runtime: false = free-running at real_time_factor
    command_lead_s: 0.1            # runtime: >= the velocity source's period (the controller's 0.1 s), or the graph stalls
    lockstep_wait_s: 1.0           # runtime: no /cmd_vel for this long (wall s) -> /clock runs on at <= real time
