# fastslam: FastSLAM 1.0 localization (docs/fastslam.md). Map frame origin = the start pose.
fastslam:
  ros__parameters:
    particles: 100
    q: 0.02                      # Eq. 1 motion noise per 0.1 m of travel (the simulator's convention)
    range_std: 0.02              # measurement noise when a scan gives none [m]
    bearing_std: 0.01            # [rad]
    association_gate: 9.21       # squared Mahalanobis distance (chi-square 2 dof, 99 %)
    new_landmark_gate: 18.42     # farther than this from every landmark: a new landmark (99.99 %)
    confirm_observations: 3      # matches after which a landmark is permanent
    provisional_miss_limit: 3    # misses in view after which a provisional landmark is pruned
    resample_threshold: 0.5      # resample when N_eff < this fraction of the particles
    sensor_max_range: 5.6        # the laser's range_max [m]
    sensor_fov_deg: 240.0        # the laser's field of view
    visibility_margin_m: 0.3
    visibility_margin_rad: 0.1
    seed: 0
    laser_x: 0.0                 # base_link -> laser offset (urdf/nao.urdf) [m, m, rad]
    laser_y: 0.0
    laser_yaw: 0.0
    odom_timeout: 0.5            # /odom older than the scan by more than this is stale [s]
    # Landmark extraction from the scan.
    scan_jump_threshold_m: 0.1   # must stay above ~4x the range noise
    scan_min_beams: 2
    scan_min_width_m: 0.01
    scan_max_width_m: 0.4
    scan_range_std: 0.03
    scan_bearing_std: 0.01
    scan_landmark_radius_m: -1.0 # < 0: estimate each landmark's radius from its width
