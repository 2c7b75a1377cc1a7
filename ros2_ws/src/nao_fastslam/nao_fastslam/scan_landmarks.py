"""Pole-like landmarks from a 2-D laser scan, as range-bearing observations for FastSLAM.

The scan is given as plain arrays (the fields of sensor_msgs/LaserScan). Beams
that are not finite (REP 117: +inf no return, -inf too close, NaN invalid) or
outside [range_min, range_max) carry no return. Contiguous returns whose ranges do not
jump by more than a threshold form a cluster; a cluster is a landmark candidate
if it has enough beams, a plausible width for a pole or small box, and is seen
whole: clusters touching either end of the scan, or next to a closer return
(partly hidden behind something), are rejected because their centre would be
biased.

A landmark is modelled as a circle: the observation is the centre, behind the
visible surface by the radius (the scenario's radius if given, else estimated
from the cluster's width).
"""
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

RADIUS_REFINEMENT_STEPS = 3


@dataclass(frozen=True)
class ScanLandmarkConfig:
    """Settings of the extractor; the defaults suit the 0.04-0.15 m radius poles and boxes of the scenarios."""

    jump_threshold_m: float = 0.1  # range jump between neighbouring beams that separates clusters
    min_beams: int = 2
    min_width_m: float = 0.01  # chord between the cluster's end points
    max_width_m: float = 0.4
    landmark_radius_m: float | None = None  # None: estimate each cluster's radius from its width
    range_std: float = 0.03  # standard deviation of the centre's range [m]
    bearing_std: float = 0.01  # ... and of its bearing [rad]

    def __post_init__(self):
        for name in ('jump_threshold_m', 'max_width_m', 'range_std', 'bearing_std'):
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


class ScanObservations(NamedTuple):
    """Observations in the laser frame, ordered by beam; unpack straight into FastSlam.update(*...)."""

    observations: np.ndarray  # (K, 2) [range, bearing] of landmark centres
    covariances: np.ndarray  # (K, 2, 2)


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
    angles = angle_min + angle_increment * np.arange(len(ranges))
    observations = [observation for observation in
                    (_centre(ranges, angles, beams, abs(angle_increment), config)
                     for beams in _clusters(ranges, range_min, range_max, config))
                    if observation is not None]
    count = len(observations)
    covariance = np.diag([config.range_std ** 2, config.bearing_std ** 2])
    return ScanObservations(np.array(observations, dtype=float).reshape(count, 2),
                            np.tile(covariance, (count, 1, 1)))


def _clusters(ranges, range_min, range_max, config):
    """Beam indices of each run of returns without a range jump that is seen whole."""
    with np.errstate(invalid='ignore'):
        has_return = np.isfinite(ranges) & (ranges >= range_min) & (ranges < range_max)
        jump = np.abs(np.diff(ranges)) > config.jump_threshold_m
    previous_returns = np.concatenate([[False], has_return[:-1]])
    starts = has_return & (~previous_returns | np.concatenate([[True], jump]))
    boundaries = np.flatnonzero(~has_return | starts)
    last_index = len(ranges) - 1
    for first in np.flatnonzero(starts):
        following = boundaries[np.searchsorted(boundaries, first, side='right'):]
        last = (following[0] if len(following) else last_index + 1) - 1
        if first == 0 or last == last_index:
            continue
        if _closer(ranges[first - 1], ranges[first]) or _closer(ranges[last + 1], ranges[last]):
            continue
        yield np.arange(first, last + 1)


def _closer(neighbour_range, edge_range):
    """True if the neighbouring beam hit something in front of the cluster's edge (the cluster is partly hidden).

    -inf (REP 117: closer than range_min) hides it too; +inf and NaN do not tell.
    """
    return bool(neighbour_range < edge_range)


def _centre(ranges, angles, beams, beam_spacing, config):
    """[range, bearing] of the circle behind the cluster, or None if the cluster is not pole-like."""
    if len(beams) < config.min_beams:
        return None
    first, last = beams[0], beams[-1]
    width = math.dist(_point(ranges, angles, first), _point(ranges, angles, last))
    if not config.min_width_m <= width <= config.max_width_m:
        return None
    third = len(beams) // 3
    surface_range = float(np.median(ranges[beams[third:len(beams) - third]]))
    bearing = 0.5 * (angles[first] + angles[last])
    if config.landmark_radius_m is not None:
        radius = config.landmark_radius_m
    else:
        radius = _radius_from_width(width + surface_range * beam_spacing, surface_range)
    return surface_range + radius, bearing


def _point(ranges, angles, beam):
    """Cartesian return of one beam in the laser frame."""
    return ranges[beam] * math.cos(angles[beam]), ranges[beam] * math.sin(angles[beam])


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
