"""Pole-like landmarks from a 2-D laser scan, as range-bearing observations for FastSLAM.

The scan is given as plain arrays (the fields of sensor_msgs/LaserScan). Each
beam is, after REP 117: a return (range_min <= r <= range_max); no return
within range (+inf or above range_max: free as far as the laser sees); or
unknown (NaN, -inf, or below range_min such as the 0.0 of a failed reading:
an erroneous reading that says nothing).

Contiguous returns whose ranges do not jump by more than a threshold form a
cluster. A cluster is a landmark (a pole or a small box standing in the open),
not a piece of a wall, only if it is
- seen whole: it touches neither end of the scan;
- free-standing: the beam just beyond each of its ends has no return, or
  returns from farther away (the background), and the surface there does not
  keep receding (the next beam is not farther again by half that jump or more:
  a wall seen at a grazing angle, broken up by range jumps). A nearer neighbour
  (an occluder) or an unknown one leaves the cluster's extent unknown;
- compact: the largest distance between any two of its points, depth
  included, is within [min_width_m, max_width_m];
- convex toward the sensor: its middle does not lie behind the chord between
  its end points by more than max_concavity_m (an inside corner).

The observation is the landmark's centre, found by the cluster's shape:
- a box corner (two straight faces meeting at a right angle, each seen over
  CORNER_MIN_BEAMS beams and CORNER_MIN_SIDE_M, which a circle through the
  points fits SHAPE_FIT_RATIO times worse than the two lines): the midpoint of
  the two far ends, the diagonal of the rectangle;
- otherwise a circle: behind the visible surface by the radius (the
  scenario's radius if given, else estimated from the cluster's width). A
  flat face (one line fits SHAPE_FIT_RATIO times better than a circle) is a
  box seen face-on: how deep it is cannot be seen, so the centre's range gets
  face_range_std (if it is the larger) instead of range_std.
Taken as a circle, a box's centre is off by 2-3 cm in range and varies with
the view: the filter then reads the box as the robot moving (docs/fastslam.md).

The scan also says where a landmark would have been seen (ScanCoverage): the
filter counts a landmark as missed only where the beams reached it.
"""
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

RADIUS_REFINEMENT_STEPS = 3
RECEDING_FRACTION = 0.5  # beyond a jump, a further rise of this fraction of it: a receding wall, not a background
CORNER_MIN_BEAMS = 5  # beams on each face of a box corner, the corner beam included
CORNER_MIN_SIDE_M = 0.05  # length of each face from the corner beam to the end beam
CORNER_ANGLE_TOLERANCE_RAD = math.radians(15.0)  # the faces meet at 90 degrees give or take this
SHAPE_FIT_RATIO = 1.5  # RMS residual of a circle fit over that of the lines: at least this for a corner or a face

UNKNOWN, RETURN, NO_RETURN = 0, 1, 2


@dataclass(frozen=True)
class ScanLandmarkConfig:
    """Settings of the extractor; the defaults suit the 0.04-0.15 m radius poles and boxes of the scenarios."""

    jump_threshold_m: float = 0.1  # range jump between neighbouring beams that separates clusters
    min_beams: int = 2
    min_width_m: float = 0.01  # largest distance between two points of the cluster
    max_width_m: float = 0.4
    max_concavity_m: float = 0.05  # the middle may lie this far behind the end points' chord (range noise)
    landmark_radius_m: float | None = None  # None: estimate each cluster's radius from its width
    range_std: float = 0.03  # standard deviation of the centre's range [m]
    bearing_std: float = 0.01  # ... and of its bearing [rad]
    face_range_std: float = 0.05  # ... of the range of a flat face's centre: the box's depth is not seen [m]

    def __post_init__(self):
        for name in ('jump_threshold_m', 'max_width_m', 'max_concavity_m', 'range_std', 'bearing_std',
                     'face_range_std'):
            _require_positive(name, getattr(self, name))
        if not (isinstance(self.min_width_m, (int, float)) and math.isfinite(self.min_width_m)
                and 0.0 <= self.min_width_m <= self.max_width_m):
            raise ValueError(f'min_width_m must be in [0, max_width_m={self.max_width_m}], got {self.min_width_m!r}')
        if isinstance(self.min_beams, bool) or not isinstance(self.min_beams, int) or self.min_beams < 1:
            raise ValueError(f'min_beams must be an integer >= 1, got {self.min_beams!r}')
        if self.landmark_radius_m is not None:
            if not (isinstance(self.landmark_radius_m, (int, float)) and math.isfinite(self.landmark_radius_m)
                    and self.landmark_radius_m >= 0.0):
                raise ValueError(f'landmark_radius_m must be None or a finite number >= 0, '
                                 f'got {self.landmark_radius_m!r}')


def _require_positive(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0.0):
        raise ValueError(f'{name} must be a finite number > 0, got {value!r}')


class ScanCoverage(NamedTuple):
    """How far each beam saw free space: its return's range, range_max with no return, 0 where unknown.

    A scan with no return at all covers nothing: a blind or disconnected laser
    reports exactly that, and a real room always returns something.
    """

    angle_min: float
    angle_increment: float
    reach: np.ndarray  # (N,) [m]


class ScanObservations(NamedTuple):
    """Observations in the laser frame, ordered by beam; unpack straight into FastSlam.update(*...)."""

    observations: np.ndarray  # (K, 2) [range, bearing] of landmark centres
    covariances: np.ndarray  # (K, 2, 2)
    coverage: ScanCoverage


def extract_landmarks(ranges, angle_min, angle_increment, range_min, range_max,
                      config: ScanLandmarkConfig = ScanLandmarkConfig()) -> ScanObservations:
    """Cluster a scan and return the range-bearing observation of each pole-like cluster's centre."""
    ranges = np.asarray(ranges, dtype=float)
    if ranges.ndim != 1:
        raise ValueError(f'ranges must be a 1-D array, got shape {ranges.shape}')
    if not (math.isfinite(angle_min) and math.isfinite(angle_increment) and angle_increment != 0.0):
        raise ValueError(f'angle_min must be finite and angle_increment finite and non-zero, '
                         f'got {angle_min!r}, {angle_increment!r}')
    if not (math.isfinite(range_min) and math.isfinite(range_max) and 0.0 <= range_min < range_max):
        raise ValueError(f'range_min and range_max must satisfy 0 <= range_min < range_max, '
                         f'got {range_min!r}, {range_max!r}')
    kinds = _beam_kinds(ranges, range_min, range_max)
    angles = angle_min + angle_increment * np.arange(len(ranges))
    with np.errstate(invalid='ignore'):
        points = np.stack([ranges * np.cos(angles), ranges * np.sin(angles)], axis=-1)
    observations, range_stds = [], []
    for beams in _clusters(ranges, kinds, config):
        if (len(beams) >= config.min_beams and _free_standing(ranges, kinds, beams)
                and _compact(points[beams], config) and _convex(points, beams, config)):
            corner = _corner_centre(points[beams])
            if corner is not None:
                observations.append((math.hypot(*corner), math.atan2(corner[1], corner[0])))
                range_stds.append(config.range_std)
            else:
                observations.append(_centre(ranges, angles, points, beams, abs(angle_increment), config))
                range_stds.append(max(config.range_std, config.face_range_std) if _flat(points[beams])
                                  else config.range_std)
    count = len(observations)
    covariances = np.zeros((count, 2, 2))
    covariances[:, 0, 0] = np.square(range_stds)
    covariances[:, 1, 1] = config.bearing_std ** 2
    reach = np.where(kinds == RETURN, ranges, np.where(kinds == NO_RETURN, range_max, 0.0))
    if not np.any(kinds == RETURN):
        reach[:] = 0.0
    return ScanObservations(np.array(observations, dtype=float).reshape(count, 2), covariances,
                            ScanCoverage(float(angle_min), float(angle_increment), reach))


def _beam_kinds(ranges, range_min, range_max):
    """UNKNOWN, RETURN or NO_RETURN per beam (REP 117; see the module docstring)."""
    with np.errstate(invalid='ignore'):
        returns = (ranges >= range_min) & (ranges <= range_max)
        no_return = ranges > range_max
    return np.where(returns, RETURN, np.where(no_return, NO_RETURN, UNKNOWN))


def _clusters(ranges, kinds, config):
    """Beam indices of each run of returns without a range jump that touches neither end of the scan."""
    has_return = kinds == RETURN
    with np.errstate(invalid='ignore'):
        jump = np.abs(np.diff(ranges)) > config.jump_threshold_m
    previous_returns = np.concatenate([[False], has_return[:-1]])
    starts = has_return & (~previous_returns | np.concatenate([[True], jump]))
    boundaries = np.flatnonzero(~has_return | starts)
    last_index = len(ranges) - 1
    for first in np.flatnonzero(starts):
        following = boundaries[np.searchsorted(boundaries, first, side='right'):]
        last = (following[0] if len(following) else last_index + 1) - 1
        if 0 < first and last < last_index:
            yield np.arange(first, last + 1)


def _free_standing(ranges, kinds, beams):
    """True if the laser sees past both ends of the cluster (module docstring): an object in front of its background."""
    for edge, step in ((beams[0], -1), (beams[-1], 1)):
        beyond, after = edge + step, edge + 2 * step
        if kinds[beyond] == UNKNOWN or (kinds[beyond] == RETURN and ranges[beyond] < ranges[edge]):
            return False
        if 0 <= after < len(ranges) and kinds[beyond] == kinds[after] == RETURN and (
                ranges[after] - ranges[beyond] >= RECEDING_FRACTION * (ranges[beyond] - ranges[edge])):
            return False
    return True


def _compact(points, config):
    """True if the largest distance between two points of the cluster lies within the width limits."""
    chord = math.dist(points[0], points[-1])
    if chord > config.max_width_m:
        return False
    extent = math.sqrt(float(np.max(np.sum((points[:, None, :] - points[None, :, :]) ** 2, axis=-1))))
    return config.min_width_m <= extent <= config.max_width_m


def _convex(points, beams, config):
    """True unless the middle third of the cluster lies behind its end points' chord by more than max_concavity_m."""
    first, last = points[beams[0]], points[beams[-1]]
    chord = last - first
    normal = np.array([chord[1], -chord[0]]) / max(math.hypot(*chord), 1e-12)
    if normal @ first < 0.0:
        normal = -normal  # pointing away from the sensor
    third = len(beams) // 3
    middle = points[beams[third:len(beams) - third]]
    return float(np.median((middle - first) @ normal)) <= config.max_concavity_m


def _corner_centre(points):
    """Centre (2,) of the box whose corner the cluster's points (n, 2) show, or None if they show no box corner.

    The corner is the point farthest from the chord of the end points; each
    face gets a total-least-squares line. The end points projected onto their
    lines are the rectangle's far vertices, so their midpoint is its centre.
    """
    first, last = points[0], points[-1]
    chord = last - first
    normal = np.array([chord[1], -chord[0]]) / max(math.hypot(*chord), 1e-12)
    corner = int(np.argmax(np.abs((points - first) @ normal)))
    faces = points[:corner + 1], points[corner:]
    if min(len(faces[0]), len(faces[1])) < CORNER_MIN_BEAMS or min(
            math.dist(points[corner], first), math.dist(points[corner], last)) < CORNER_MIN_SIDE_M:
        return None
    (start, along_start, residual_start), (end, along_end, residual_end) = (_line(face) for face in faces)
    if abs(math.acos(min(1.0, abs(float(along_start @ along_end)))) - 0.5 * math.pi) > CORNER_ANGLE_TOLERANCE_RAD:
        return None
    lines_rms = math.sqrt((np.sum(residual_start ** 2) + np.sum(residual_end ** 2))
                          / (len(residual_start) + len(residual_end)))
    if _circle_rms(points) < SHAPE_FIT_RATIO * lines_rms:
        return None
    far_start = start + along_start * float((first - start) @ along_start)
    far_end = end + along_end * float((last - end) @ along_end)
    return 0.5 * (far_start + far_end)


def _flat(points):
    """True if one straight line fits the points (n, 2) SHAPE_FIT_RATIO times better than a circle: a box face."""
    if len(points) < CORNER_MIN_BEAMS:
        return False
    _, _, residual = _line(points)
    return _circle_rms(points) >= SHAPE_FIT_RATIO * math.sqrt(float(np.mean(residual ** 2)))


def _line(points):
    """Total-least-squares line through points (n, 2): a point on it, its unit direction, signed residuals (n,)."""
    mean = points.mean(axis=0)
    _, _, axes = np.linalg.svd(points - mean)
    return mean, axes[0], (points - mean) @ axes[1]


def _circle_rms(points):
    """RMS distance of the points (n, 2) from their algebraic least-squares circle (Kasa fit)."""
    design = np.column_stack([2.0 * points, np.ones(len(points))])
    solution = np.linalg.lstsq(design, np.sum(points ** 2, axis=1), rcond=None)[0]
    centre = solution[:2]
    radius = math.sqrt(max(float(solution[2] + centre @ centre), 0.0))
    return math.sqrt(float(np.mean((np.hypot(*(points - centre).T) - radius) ** 2)))


def _centre(ranges, angles, points, beams, beam_spacing, config):
    """[range, bearing] of the circle behind the cluster."""
    first, last = beams[0], beams[-1]
    third = len(beams) // 3
    surface_range = float(np.median(ranges[beams[third:len(beams) - third]]))
    bearing = 0.5 * (angles[first] + angles[last])
    if config.landmark_radius_m is not None:
        radius = config.landmark_radius_m
    else:
        width = math.dist(points[first], points[last])
        radius = _radius_from_width(width + surface_range * beam_spacing, surface_range)
    return surface_range + radius, bearing


def _radius_from_width(silhouette_width, surface_range):
    """Radius of a circle whose silhouette, seen from surface_range in front of it, is silhouette_width wide.

    The end beams fall inside the silhouette by half a beam spacing on average,
    hence the spacing the caller adds. The tangent points of a circle of radius
    r whose centre is at D = s + r are 2 r sqrt(1 - r^2 / D^2) apart; solved for r
    by fixed-point iteration, which converges in a few steps because r << s.
    """
    half_width = 0.5 * silhouette_width
    radius = half_width
    for _ in range(RADIUS_REFINEMENT_STEPS):
        radius = half_width * (surface_range + radius) / math.sqrt(surface_range ** 2 + 2.0 * surface_range * radius)
    return radius
