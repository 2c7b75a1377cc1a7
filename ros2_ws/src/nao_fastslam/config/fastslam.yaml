# fastslam: FastSLAM 1.0 localization (docs/fastslam.md). Map frame origin = the start pose.
# Every parameter is read-only while the node runs except the gates, the frames, the timeouts and the scan_*
# extraction settings (`ros2 param describe` says which, with the ranges).
fastslam:
  ros__parameters:
    particles: 100
    q: 0.02                      # Eq. 1 motion noise per 0.1 m of travel (the simulator's convention)
    association_gate: 9.21       # squared Mahalanobis distance (chi-square 2 dof, 99 %)
    new_landmark_gate: 18.42     # farther than this from every landmark: a new landmark (99.99 %)
    confirm_observations: 7      # matches after which a landmark is published and weighs the particles
    static_radius_m: 0.12        # a landmark observed farther than this from where it was first seen: moving, dropped
    max_evidence: 20             # existence counter cap: a landmark in view but gone is removed after <= 21 scans
    resample_threshold: 0.5      # resample when N_eff < this fraction of the particles
    sensor_max_range: 5.6        # the laser's range_max [m]
    sensor_fov_deg: 240.0        # the laser's field of view
    visibility_margin_m: 0.3     # a landmark counts as missed only this far inside the range, and where the
    visibility_margin_rad: 0.1   # beams within this of its bearing reached to within visibility_margin_m of it
    seed: 0
    laser_x: 0.0                 # base_link -> laser offset (urdf/nao.urdf) [m, m, rad]
    laser_y: 0.0
    laser_yaw: 0.0
    laser_frame: laser           # scans in another frame are dropped
    odom_frame: odom             # odometry in another frame is dropped
    odom_timeout: 0.5            # /odom older than the scan by more than this is stale [s]
    reset_on_clock_jump_s: 1.0   # /clock jumping back by more than this (a simulator reset) resets the filter
    # Landmark extraction from the scan.
    scan_jump_threshold_m: 0.1   # must stay above ~4x the range noise
    scan_min_beams: 2
    scan_min_width_m: 0.01       # extent (largest distance between two points) of a landmark cluster
    scan_max_width_m: 0.4
    scan_max_concavity_m: 0.05   # an inside corner is not a pole
    scan_range_std: 0.03
    scan_bearing_std: 0.01
    scan_face_range_std: 0.05    # range std of a box seen face-on: its depth is not seen
    scan_landmark_radius_m: -1.0 # < 0: estimate each landmark's radius from its width
