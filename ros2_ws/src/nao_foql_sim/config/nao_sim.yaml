# nao_sim: the pybullet NAO simulator (docs/sim.md).
nao_sim:
  ros__parameters:
    scenario: paper_two_obstacles  # a shipped scenario name or a YAML path
    seed: 0                        # motion noise and laser noise streams
    real_time_factor: 1.0          # sim time / wall time; 0 = as fast as possible
    control_rate_hz: 50.0          # walker step; a whole multiple of the 10 Hz scan
    motion_noise_q: -1.0           # Eq. 1 noise per 0.1 m of travel; < 0 = the scenario's value
    command_timeout_s: 0.5         # no /cmd_vel for this long -> the robot stops
    gui: false                     # open the pybullet window (needs a display)
    model: primitive               # primitive (this package's URDF) | qibullet (if installed)
