# fpi_controller: fractional PI^alpha path tracking (paper Eq. 9), defaults from the paper.
fpi_controller:
  ros__parameters:
    rate_hz: 10.0              # control rate; the GL sample time is 1 / rate_hz
    reference: progress        # progress: the robot's foot on the path, no stop at corners | time: the paper's x_D(t)
    walking_speed_mps: 0.16    # speed along the path (clamped to max_forward_mps); the paper walks 0.1
    heading_lookahead_m: 0.3   # progress: heading of the chord to the path point this far ahead [m]
    approach_time_s: 0.5       # progress: speed <= remaining length / this, for the last metres [s]
    goal_tolerance_m: 0.05
    memory_s: 30.0             # Grunwald-Letnikov short memory (docs/fpi.md: accuracy vs length)
    max_lead_m: 0.15           # time: the desired pose waits when the robot is this far behind [m]
    max_heading_lag_rad: 0.35  # ... or when the robot's heading lags the desired one by more than this
    pose_timeout: 0.5          # /slam/pose older than this -> zero velocity
    fresh_pose_age_s: 0.15     # a tick with an older pose waits for the next pose (lockstep with localization)
    require_monitor: true      # walk only on poses whose scan obstacle_monitor has checked (/foql/monitor/checked)
    # G(s) = kp + ki / s^alpha per robot-frame axis; each must lie in (0, 2).
    kp_longitudinal: 0.9
    ki_longitudinal: 0.1
    alpha_longitudinal: 0.1
    kp_lateral: 0.9
    ki_lateral: 0.1
    alpha_lateral: 0.1
    kp_heading: 0.9
    ki_heading: 0.1
    alpha_heading: 0.1
    # NAO walking limits (nao_fpi_controller/limits.py says where they come from).
    max_forward_mps: 0.16
    max_backward_mps: 0.08
    max_lateral_mps: 0.06
    max_yaw_rate_rps: 0.5
