# obstacle_monitor: raises /foql/alert when d_ro <= trigger_distance (paper: 0.35 m).
obstacle_monitor:
  ros__parameters:
    trigger_distance: 0.35       # d_ro threshold [m]
    safe_distance: 0.3           # while avoiding, only a new obstacle closer than this re-triggers [m]
    min_beams: 3                 # returns needed inside trigger_distance (against single noisy beams)
    sector_half_angle_deg: 90.0  # only returns within this angle of the heading count
    perception_radius: 1.5       # returns within this range go into the alert as obstacle points [m]
    same_obstacle_radius: 0.15   # a return this close to a reported point belongs to the same obstacle [m]
    path_clearance: 0.27         # returns this close to the rest of the followed path ask for a new plan [m]
    pose_timeout: 0.5            # /slam/pose older than the scan by more than this: scan ignored [s]
    laser_x: 0.0                 # base_link -> laser offset (from the URDF) [m, m, rad]
    laser_y: 0.0
    laser_yaw: 0.0
