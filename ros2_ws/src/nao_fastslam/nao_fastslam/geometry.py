"""Planar pose algebra shared by the filter, the scan extractor and the node.

A pose is [x, y, theta] (metres, radians). Arrays of poses put the component
first, shape (3, ...), as everywhere in this package (see models.py for why);
a single pose is simply a (3,) array. tf2 is not available to the project, so
the map->odom correction and the covariance layouts that the ROS messages need
are computed here.
"""
import numpy as np

TWO_PI = 2.0 * np.pi


def wrap_angle(angle):
    """Wrap angle(s) to [-pi, pi] so that differences of headings stay small.

    Rounding to the nearest turn is several times faster than a floating-point
    modulo, and this runs on every innovation of every particle.
    """
    angle = np.asarray(angle, dtype=float)
    return angle - TWO_PI * np.rint(angle / TWO_PI)


def compose(pose, relative):
    """Return pose (+) relative: `relative`, given in the frame of `pose`, expressed in pose's parent frame."""
    pose = np.asarray(pose, dtype=float)
    relative = np.asarray(relative, dtype=float)
    cos_t, sin_t = np.cos(pose[2]), np.sin(pose[2])
    x = pose[0] + cos_t * relative[0] - sin_t * relative[1]
    y = pose[1] + sin_t * relative[0] + cos_t * relative[1]
    return np.stack(np.broadcast_arrays(x, y, wrap_angle(pose[2] + relative[2])))


def inverse(pose):
    """Return the pose of the parent frame seen from `pose`, so that compose(pose, inverse(pose)) = 0."""
    pose = np.asarray(pose, dtype=float)
    cos_t, sin_t = np.cos(pose[2]), np.sin(pose[2])
    x = -cos_t * pose[0] - sin_t * pose[1]
    y = sin_t * pose[0] - cos_t * pose[1]
    return np.stack([x, y, wrap_angle(-pose[2])])


def relative_pose(from_pose, to_pose):
    """Return `to_pose` expressed in the frame of `from_pose` (the inverse of compose)."""
    return compose(inverse(from_pose), to_pose)


def map_to_odom(map_pose, odom_pose):
    """Return the map->odom correction T_map_odom = T_map_base * T_odom_base^-1.

    map_pose is the FastSLAM estimate of base_link in `map`, odom_pose the
    odometry pose of base_link in `odom` at the same time.
    """
    return compose(map_pose, inverse(odom_pose))


def pose_covariance_6x6(covariance_3x3):
    """Embed an [x, y, theta] covariance in the row-major 6x6 (x, y, z, roll, pitch, yaw) layout of ROS.

    z, roll and pitch are not estimated by a planar filter and get zero variance.
    """
    covariance_3x3 = np.asarray(covariance_3x3, dtype=float)
    if covariance_3x3.shape != (3, 3):
        raise ValueError(f'covariance_3x3 must have shape (3, 3), got {covariance_3x3.shape}')
    full = np.zeros((6, 6))
    planar = [0, 1, 5]
    full[np.ix_(planar, planar)] = covariance_3x3
    return full.reshape(36)


def covariance_ellipse(covariance_2x2, n_sigma=2.0):
    """Return (major, minor, angle): the semi-axes of the n-sigma ellipse and the heading of its major axis.

    For drawing landmark uncertainty as markers.
    """
    covariance_2x2 = np.asarray(covariance_2x2, dtype=float)
    if covariance_2x2.shape != (2, 2):
        raise ValueError(f'covariance_2x2 must have shape (2, 2), got {covariance_2x2.shape}')
    if not n_sigma > 0.0:
        raise ValueError(f'n_sigma must be > 0, got {n_sigma!r}')
    eigenvalues, eigenvectors = np.linalg.eigh(0.5 * (covariance_2x2 + covariance_2x2.T))
    eigenvalues = np.clip(eigenvalues, 0.0, None)
    major_axis = eigenvectors[:, 1]
    angle = float(np.arctan2(major_axis[1], major_axis[0]))
    return float(n_sigma * np.sqrt(eigenvalues[1])), float(n_sigma * np.sqrt(eigenvalues[0])), angle


def yaw_from_quaternion(x, y, z, w):
    """Heading of a planar orientation given as a quaternion (geometry_msgs/Quaternion fields)."""
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def quaternion_from_yaw(yaw):
    """Quaternion (x, y, z, w) of a rotation by yaw about the vertical axis."""
    return 0.0, 0.0, float(np.sin(0.5 * yaw)), float(np.cos(0.5 * yaw))
