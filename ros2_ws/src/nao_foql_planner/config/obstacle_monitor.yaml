# obstacle_monitor: owns the local obstacle map (/foql/local_map) and raises /foql/alert when
# d_ro <= trigger_distance (paper: 0.35 m) or when the followed path is no longer safe.
# The monitor's thresholds may change at runtime (`ros2 param set`); the map's are read-only.
obstacle_monitor:
  ros__parameters:
    trigger_distance: 0.35       # d_ro threshold [m]
    safe_distance: 0.3           # known obstacles (after a plan) trigger inside this [m]
    min_beams: 3                 # returns needed inside the threshold (against single noisy beams)
    sector_half_angle_deg: 90.0  # only returns within this angle of the goal direction count
    perception_radius: 1.5       # map points within this range go into the alert [m]
    same_obstacle_radius: 0.15   # a return this close to a reported map cell belongs to a known obstacle [m]
    path_clearance: 0.30         # map points this close to the rest of the followed path ask for a new plan [m]
                                 # (the planner keeps 0.35 m; with 0.32 m, 0.30 here let new noisy returns of
                                 # the narrow passage's walls invalidate every plan through it, and 0.27 let
                                 # the robot pass corners seen late at 0.25-0.27 m)
    path_end_tolerance: 0.15     # the avoidance path is finished this close to its end [m]
    plan_timeout_s: 2.0          # an alert with no answer this long is raised again, with the map as it is then
                                 # [s]: the planner waiting no_path_timeout_s (15 s) for a safe path plans anew
    min_replan_interval_s: 0.5   # a new alert (a replan) waits this long after the last one: at most 2 replans/s
    pose_timeout: 0.5            # a scan whose /slam/pose does not come within this is dropped [s]
    map_publish_rate_hz: 2.0     # /foql/local_map (also published right before every alert)
    laser_frame: laser           # scans in another frame are dropped
    laser_x: 0.0                 # base_link -> laser offset (from the URDF) [m, m, rad]
    laser_y: 0.0
    laser_yaw: 0.0
    # The local obstacle map (nao_foql_planner/local_map.py says why these values); read-only.
    map_resolution_m: 0.025      # cell size [m]: quantisation stays well inside the 0.35 m planning margin
    map_size_m: 10.0             # side of the rolling window [m]
    map_recentre_distance_m: 0.5 # the window re-centres when the robot is this far from its centre [m]
    map_mark_min_range_m: 0.15   # returns nearer than this are not marked: the robot's footprint [m]
    map_mark_max_range_m: 4.0    # returns farther than this are not marked [m]
    map_clear_max_range_m: 4.0   # beams clear free space up to this range [m]
    map_hit_log_odds: 2.5        # added to a cell by a return: one return makes it occupied
    map_miss_log_odds: 1.0       # removed from a cell a beam crosses
    map_min_log_odds: -2.0
    map_max_log_odds: 3.5
    map_occupied_log_odds: 0.5   # at or above: occupied
    map_free_log_odds: -0.5      # at or below: free (between: unknown)
    map_guard_cells: 2           # cells around a scan's return that its own beams do not clear
