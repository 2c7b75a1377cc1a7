# safety_stop: the last line of defence between the controller and the robot (docs/safety_stop.md).
# Republishes input_topic on output_topic, or zero while >= min_points returns lie in the stop zone:
# returns p (base_link) with p . v > 0 and |p| <= stop_distance_m + |v| * reaction_time_s.
safety_stop:
  ros__parameters:
    input_topic: /cmd_vel_nav    # Twist from the controller (read-only)
    output_topic: /cmd_vel       # Twist to the simulator / the real-NAO bridge (read-only)
    laser_frame: laser           # frame_id of /scan; scans in another frame are dropped (read-only)
    laser_x: 0.0                 # base_link -> laser offset (urdf/nao.urdf) [m, m, rad] (read-only)
    laser_y: 0.0
    laser_yaw: 0.0
    stop_distance_m: 0.22        # nothing comes closer than this (robot centre to return) while moving [m]
    reaction_time_s: 0.3         # scan period + command period + latency: braking margin |v| * this [s]
    min_points: 3                # returns in the zone that stop the robot (one or two noisy beams do not)
    min_valid_fraction: 0.5      # fewer valid beams (REP 117) along the motion than this: scan blind, stopped
    scan_timeout_s: 0.35         # no fresh scan for this long: scan stale, stopped (three missed 10 Hz scans) [s]
    command_timeout_s: 0.5       # no input command for this long: one zero command [s]
