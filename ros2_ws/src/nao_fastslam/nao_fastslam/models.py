"""Motion and observation models of FastSLAM (paper Eq. 1-3) and their Jacobians.

Motion (Eq. 1): R_t = R_{t-1} + u_t + n_t in the map frame. u_t is the odometry
increment: odometry reports it in the robot's body frame (the frame of the
previous /odom pose), and each particle rotates it by its own heading, so that a
particle whose heading is wrong also walks in the wrong direction, as the robot
would if its heading were wrong.

The noise n_t mirrors the simulator's convention (nao_foql_sim.motion_model, not
imported: packages meet only on topics): q is the standard deviation per 0.1 m
of travel, the variance grows with the travel of the increment, and turning
counts as 0.1 m of travel per radian. So the filter's predicted spread matches
the drift the simulator injects, whatever the odometry rate.

Observation (Eq. 2-3): a landmark at m is seen from the laser at range d and
bearing phi, with m = s_xy + d [cos(s_theta + phi), sin(s_theta + phi)], where s
is the laser pose: the robot pose composed with the fixed base_link->laser offset.

Arrays put the component first: poses (3, ...), landmarks and observations
(2, ...), Jacobians (2, n, ...). The filter evaluates these models on grids of
particles x landmarks, and with the component first every arithmetic operation
runs over contiguous memory, several times faster than over interleaved
components or through matmul on stacks of 2 x 2 matrices.
"""
import numpy as np

from nao_fastslam.geometry import compose, wrap_angle

REFERENCE_STEP_M = 0.1
TURN_TRAVEL_M_PER_RAD = 0.1
MIN_RANGE_SQUARED = 1e-12


def travel(increment):
    """Travel of increment(s) [dx, dy, dtheta] in metres: the distance walked plus 0.1 m per radian turned."""
    increment = np.asarray(increment, dtype=float)
    return np.hypot(increment[0], increment[1]) + TURN_TRAVEL_M_PER_RAD * np.abs(increment[2])


def motion_noise_std(increment, q):
    """Per-component standard deviation of n_t (Eq. 1): q * sqrt(travel / 0.1 m)."""
    if not (np.isfinite(q) and q >= 0.0):
        raise ValueError(f'q must be a finite number >= 0, got {q!r}')
    return q * np.sqrt(travel(increment) / REFERENCE_STEP_M)


def map_increment(poses, body_increment):
    """Express a body-frame increment [dx, dy, dtheta] in the map frame of each pose (rotation by its heading)."""
    poses = np.asarray(poses, dtype=float)
    body_increment = np.asarray(body_increment, dtype=float)
    cos_t, sin_t = np.cos(poses[2]), np.sin(poses[2])
    dx = cos_t * body_increment[0] - sin_t * body_increment[1]
    dy = sin_t * body_increment[0] + cos_t * body_increment[1]
    return np.stack(np.broadcast_arrays(dx, dy, body_increment[2]))


def sample_motion(poses, body_increment, q, rng):
    """Draw R_t = R_{t-1} + u_t + n_t (Eq. 1) for each pose, u_t the body increment rotated into the map frame."""
    poses = np.asarray(poses, dtype=float)
    increment = map_increment(poses, body_increment)
    moved = poses + increment + rng.normal(size=increment.shape) * motion_noise_std(increment, q)
    moved[2] = wrap_angle(moved[2])
    return moved


def sensor_poses(poses, laser_offset):
    """Laser pose(s) in the map frame from robot pose(s) and the base_link->laser offset [x, y, yaw]."""
    offset = np.asarray(laser_offset, dtype=float).reshape((3,) + (1,) * (np.ndim(poses) - 1))
    return compose(poses, offset)


def expected_observations(laser_poses, landmarks):
    """Expected [range, bearing] (2, ...) of landmark(s) (2, ...) from laser pose(s) (3, ...): Eq. 2-3 inverted."""
    dx, dy, range_squared = _offsets(laser_poses, landmarks)
    return _range_bearing(dx, dy, range_squared, laser_poses)


def predict_observations(laser_poses, landmarks):
    """expected_observations and its Jacobian H = dz/dm (2, 2, ...) with respect to the landmark position."""
    dx, dy, range_squared = _offsets(laser_poses, landmarks)
    z = _range_bearing(dx, dy, range_squared, laser_poses)
    jacobian = np.stack([np.stack([dx / z[0], dy / z[0]]),
                         np.stack([-dy / range_squared, dx / range_squared])])
    return z, jacobian


def _offsets(laser_poses, landmarks):
    laser_poses = np.asarray(laser_poses, dtype=float)
    landmarks = np.asarray(landmarks, dtype=float)
    dx = landmarks[0] - laser_poses[0]
    dy = landmarks[1] - laser_poses[1]
    return dx, dy, np.maximum(dx * dx + dy * dy, MIN_RANGE_SQUARED)


def _range_bearing(dx, dy, range_squared, laser_poses):
    return np.stack([np.sqrt(range_squared), wrap_angle(np.arctan2(dy, dx) - np.asarray(laser_poses)[2])])


def landmark_from_observation(laser_poses, z):
    """Landmark position(s) seen at [range, bearing] (Eq. 2-3), and the Jacobian dm/dz that maps its noise."""
    laser_poses = np.asarray(laser_poses, dtype=float)
    z = np.asarray(z, dtype=float)
    distance, heading = z[0], laser_poses[2] + z[1]
    cos_h, sin_h = np.cos(heading), np.sin(heading)
    position = np.stack([laser_poses[0] + distance * cos_h, laser_poses[1] + distance * sin_h])  # Eq. 2, Eq. 3
    jacobian = np.stack([np.stack([cos_h, -distance * sin_h]),
                         np.stack([sin_h, distance * cos_h])])
    return position, jacobian


def pose_jacobian(landmark_jacobian, robot_poses, laser_poses):
    """Jacobian dz/dR (2, 3, ...) of [range, bearing] with respect to the robot pose [x, y, theta].

    Moving the laser by d moves z by -H d (H = dz/dm, from predict_observations);
    turning the robot swings the laser round the lever arm from base_link to the
    laser and turns its bearing axis, so the theta column gets both.
    """
    landmark_jacobian = np.asarray(landmark_jacobian, dtype=float)
    lever_x = laser_poses[0] - robot_poses[0]
    lever_y = laser_poses[1] - robot_poses[1]
    theta_column = np.stack([landmark_jacobian[0, 0] * lever_y - landmark_jacobian[0, 1] * lever_x,
                             landmark_jacobian[1, 0] * lever_y - landmark_jacobian[1, 1] * lever_x - 1.0])
    return np.concatenate([-landmark_jacobian, theta_column[:, None]], axis=1)
