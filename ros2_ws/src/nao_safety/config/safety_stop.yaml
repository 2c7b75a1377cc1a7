# safety_stop: the last line of defence between the controller and the robot (docs/safety_stop.md).
# Republishes input_topic on output_topic, or zero while >= min_points returns lie in the stop zone:
# returns p (base_link) with p . v > 0 and |p| <= stop_distance_m + |v| * reaction_time_s.
# "runtime": may be changed with set_parameters while the node runs; the rest is read-only.
safety_stop:
  ros__parameters:
    input_topic: /cmd_vel_nav    # Twist from the controller
    output_topic: /cmd_vel       # Twist to the simulator / the real-NAO bridge
    laser_frame: laser           # frame_id of /scan; scans in another frame are dropped
    laser_x: 0.0                 # base_link -> laser offset (urdf/nao.urdf) [m, m, rad]
    laser_y: 0.0
    laser_yaw: 0.0
    stop_distance_m: 0.22        # runtime: nothing comes closer than this (robot centre to return) while moving [m]
    reaction_time_s: 0.3         # runtime: scan period + command period + latency; braking margin |v| * this [s]
    min_points: 3                # runtime: returns in the zone that stop the robot (one or two noisy beams do not)
    min_valid_fraction: 0.5      # runtime: fewer valid beams (REP 117) along the motion than this: scan blind
    scan_timeout_s: 0.35         # runtime: no fresh scan for this long: scan stale, stopped (3 missed 10 Hz scans) [s]
    command_timeout_s: 0.5       # runtime: no input command for this long: one zero command [s]
