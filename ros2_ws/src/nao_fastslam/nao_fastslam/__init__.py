"""FastSLAM 1.0 localization from the head laser and odometry, with unknown data association."""
