# nao_bridge: a real NAO over NAOqi with the simulator's topics (docs/nao_bridge.md).
# "runtime": may be changed with set_parameters while the node runs; the rest is read-only.
nao_bridge:
  ros__parameters:
    # Where the robot is. bringup passes nao_ip/nao_port from --nao-ip/--nao-port.
    nao_ip: ""                   # the robot's address; required
    nao_port: 9559               # NAOqi 2.9 with credentials: 9503 (tcps)
    nao_user: ""                 # NAOqi 2.9 only; empty = plain tcp, no login
    nao_password: ""
    connect_timeout_s: 5.0       # an unreachable robot is reported within this time
    call_timeout_s: 2.0          # a query or move() unanswered this long = link lost
    motion_timeout_s: 30.0       # wakeUp, goToPosture, stopMove, rest may take this long
    reconnect_initial_s: 0.5     # back-off after a lost link, doubling ...
    reconnect_max_s: 8.0         # ... up to this
    # Start-up and shutdown.
    wake_up_on_start: true       # ALMotion.wakeUp, then start_posture and moveInit
    start_posture: "StandInit"   # "" = no posture (ALRobotPosture names: Stand, StandInit, Crouch, ...)
    posture_speed: 0.5           # fraction of the maximum joint speed for postures
    shutdown_posture: ""         # runtime: after the stop at shutdown, e.g. "Crouch"; "" = stay standing
    rest_on_shutdown: false      # runtime: ALMotion.rest (crouch, motors off) after that
    # Walking (/cmd_vel -> ALMotion.move in m/s, clamped to these limits).
    command_timeout_s: 0.5       # no /cmd_vel for this long -> stopMove
    max_step_gait: true          # move config with ALMotion's largest steps, so 0.16 m/s is reachable
    max_forward_mps: 0.16        # NAO's walking limits (nao_fpi_controller/limits.py)
    max_backward_mps: 0.08
    max_lateral_mps: 0.06
    max_yaw_rate_rps: 0.5
    # Outputs (rates in wall time).
    odom_rate_hz: 20.0
    odom_use_sensors: true       # the torso pose (getPosition) from the joint sensors rather than the commands
    heartbeat_rate_hz: 10.0      # ALMemory NaoFoql/Bridge/Heartbeat, watched by the on-robot watchdog
    joint_states_rate_hz: 10.0
    scan_source: "laser_head"    # laser_head: ALLaser of the NAO laser head; none: /scan comes from another driver
    scan_rate_hz: 10.0
    missing_beam_value: "nan"    # a beam ALLaser wrote no row for: nan = unknown (an URG error code looks the same
                                 # as nothing within range; REP 117), inf = no return (only for rooms all within
                                 # 5.6 m and surfaces that always reflect)
    publish_sonar: true          # sonar/left, sonar/right (sensor_msgs/Range)
