"""Obstacle monitor: when must avoidance start (paper section 3.3, d_ro <= 0.35 m)?

d_ro is the smallest distance from the robot's centre (base_link) to a laser
return. A single noisy beam must not start a plan, so a trigger needs at least
`min_beams` returns inside the trigger distance (as Nav2's Collision Monitor
counts points in a polygon). Only returns ahead count, "ahead" meaning toward
the goal when it is known (else along the heading): an obstacle already passed,
seen sideways by the 240 degree laser, needs no avoidance.

Hysteresis: once an alert is raised, its obstacle points are known. While the
avoidance path is followed (walking along an obstacle's edge keeps d_ro near
the safe distance by design) only a new return, far from every known point,
closer than the safe distance re-triggers. After the path, a new obstacle
triggers at the trigger distance again, a known one only inside the safe
distance (the robot drifted into danger), so the robot rejoining its course
next to the obstacle it just avoided does not start another plan.

Path validation: the board was built from what the laser saw at the trigger
pose, never an obstacle's far side. While a path is followed, if returns seen
now lie closer than `path_clearance` to the rest of the path (at least
`min_beams` of them), the path is no longer safe and an alert asks for a new
plan from here, with every point known so far.
"""
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MonitorConfig:
    trigger_distance: float = 0.35   # d_ro threshold [m] (paper)
    safe_distance: float = 0.3       # danger radius [m] (paper); re-trigger threshold while avoiding
    min_beams: int = 3               # returns needed inside trigger_distance
    sector_half_angle: float = math.radians(90.0)  # returns within this angle of the heading count
    perception_radius: float = 1.5   # returns within this range are reported as obstacle points [m]
    same_obstacle_radius: float = 0.15  # a return this close to a reported point is the same obstacle [m]
    path_clearance: float = 0.27     # returns closer than this to the rest of the path invalidate it [m]
    laser_x: float = 0.0             # base_link -> laser offset [m, m, rad]
    laser_y: float = 0.0
    laser_yaw: float = 0.0

    def __post_init__(self):
        for name in ('trigger_distance', 'safe_distance', 'perception_radius', 'same_obstacle_radius',
                     'path_clearance'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
        if self.safe_distance > self.trigger_distance:
            raise ValueError(f'safe_distance ({self.safe_distance}) must not exceed trigger_distance '
                             f'({self.trigger_distance})')
        if self.perception_radius < self.trigger_distance:
            raise ValueError(f'perception_radius ({self.perception_radius}) must be >= trigger_distance '
                             f'({self.trigger_distance})')
        if not (isinstance(self.min_beams, int) and self.min_beams >= 1):
            raise ValueError(f'min_beams must be an integer >= 1, got {self.min_beams!r}')
        if not (0.0 < self.sector_half_angle <= math.pi):
            raise ValueError(f'sector_half_angle must be in (0, pi] rad, got {self.sector_half_angle!r}')
        for name in ('laser_x', 'laser_y', 'laser_yaw'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'{name} must be finite, got {getattr(self, name)!r}')


def scan_points_in_base(ranges, angle_min, angle_increment, range_min, range_max, config):
    """Valid returns of a LaserScan as (N, 2) points in base_link.

    Inf (no return, REP 117), NaN and ranges outside [range_min, range_max] are dropped.
    """
    ranges = np.asarray(ranges, dtype=float)
    angles = angle_min + angle_increment * np.arange(ranges.size) + config.laser_yaw
    valid = np.isfinite(ranges) & (ranges >= range_min) & (ranges <= range_max)
    r, a = ranges[valid], angles[valid]
    return np.column_stack([config.laser_x + r * np.cos(a), config.laser_y + r * np.sin(a)])


def base_to_map(points, pose):
    """(N, 2) base_link points -> map, for a robot pose (x, y, yaw) in map."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.column_stack([x + c * points[:, 0] - s * points[:, 1], y + s * points[:, 0] + c * points[:, 1]])


@dataclass
class Alert:
    d_ro: float               # min distance to any return ahead [m]
    beams_in_range: int       # returns ahead inside trigger_distance
    obstacle_points: np.ndarray  # (N, 2) map frame, returns within perception_radius


class ObstacleMonitor:
    """Decides, scan by scan, whether to raise an obstacle alert."""

    def __init__(self, config=MonitorConfig()):
        self.config = config
        self.avoiding = False
        self._reported = np.empty((0, 2))
        self._path = np.empty((0, 2))

    def start_avoiding(self, path_xy=None):
        """An avoidance path (map frame, if given) is being followed: suppress re-triggers, validate the path."""
        self.avoiding = True
        self._path = np.empty((0, 2)) if path_xy is None else np.asarray(path_xy, dtype=float).reshape(-1, 2)

    def finish_avoiding(self):
        """The avoidance path is done: obstacles ahead may trigger again."""
        self.avoiding = False
        self._path = np.empty((0, 2))

    def _path_violations(self, points_map, robot_xy):
        """Which points lie within path_clearance of the path from its waypoint nearest the robot on."""
        if not len(self._path) or not len(points_map):
            return np.zeros(len(points_map), dtype=bool)
        rest = self._path[np.argmin(np.linalg.norm(self._path - robot_xy, axis=1)):]
        offsets = points_map[:, None, :] - rest[None, :, :]
        return np.linalg.norm(offsets, axis=2).min(axis=1) < self.config.path_clearance

    def update(self, points_base, pose, goal_xy=None):
        """Return an Alert if this scan (points in base_link, robot pose in map) must trigger, else None."""
        config = self.config
        points_base = np.asarray(points_base, dtype=float).reshape(-1, 2)
        if not np.all(np.isfinite(pose)):
            raise ValueError(f'pose must be finite, got {pose!r}')
        distances = np.hypot(points_base[:, 0], points_base[:, 1])
        points_map = base_to_map(points_base, pose)
        reference = pose[2] if goal_xy is None else math.atan2(goal_xy[1] - pose[1], goal_xy[0] - pose[0])
        bearings = np.arctan2(points_map[:, 1] - pose[1], points_map[:, 0] - pose[0]) - reference
        ahead = np.abs(np.arctan2(np.sin(bearings), np.cos(bearings))) <= config.sector_half_angle
        known = self._known(points_map)
        if self.avoiding:
            threshold = np.where(known, -np.inf, config.safe_distance)
        else:
            threshold = np.where(known, config.safe_distance, config.trigger_distance)
        close = ahead & (distances <= threshold)
        blocking = self._path_violations(points_map, np.asarray(pose[:2], dtype=float))
        if max(np.count_nonzero(close), np.count_nonzero(blocking)) < config.min_beams:
            return None
        nearby = points_map[distances <= config.perception_radius]
        self._reported = np.vstack([self._reported, nearby])
        known_nearby = self._reported[np.linalg.norm(self._reported - pose[:2], axis=1) <= config.perception_radius]
        self.avoiding = True
        self._path = np.empty((0, 2))
        return Alert(d_ro=float(distances[ahead].min()) if ahead.any() else float(distances.min()),
                     beams_in_range=int(max(np.count_nonzero(close), np.count_nonzero(blocking))),
                     obstacle_points=known_nearby)

    def _known(self, points_map):
        """Which points lie within same_obstacle_radius of a point already reported."""
        if not self._reported.size or not len(points_map):
            return np.zeros(len(points_map), dtype=bool)
        offsets = points_map[:, None, :] - self._reported[None, :, :]
        return np.linalg.norm(offsets, axis=2).min(axis=1) <= self.config.same_obstacle_radius

    def d_ro(self, points_base):
        """Minimum distance from the robot's centre to any return (all directions) [m]; inf if none."""
        points_base = np.asarray(points_base, dtype=float).reshape(-1, 2)
        return float(np.hypot(points_base[:, 0], points_base[:, 1]).min()) if len(points_base) else math.inf
