"""The stop zone: does one velocity command, against one laser scan, bring the robot onto a return?

In the spirit of Nav2's Collision Monitor (a STOP polygon with min_points), but
the zone follows the motion instead of being a fixed polygon. For a command
with translation v = (vx, vy) in base_link, a return p (base_link, measured
from the robot's centre) is in the zone when

    p . v > 0                                        (the motion brings the robot closer to p)
    |p| <= stop_distance + |v| * reaction_time       (the zone's reach: stop distance + braking margin)

and the command is stopped when at least min_points returns are in the zone.
The braking margin is the distance the robot covers between a return entering
the zone and the zero command taking effect (one scan period + one command
period + latency), so a return first seen inside the reach is never closer
than stop_distance when the robot halts. Turning in place or standing has no
zone: a circular footprint approaches nothing by turning.

Laser beams follow REP 117: a finite range in [range_min, range_max] is a
return, +inf is "nothing within range" (free), and NaN, -inf and any other
finite value (0.0 and below range_min included) are erroneous: never free.
When fewer than min_valid_fraction of the beams that point along the motion
are valid (a return or +inf), the scan is blind there and the command is
stopped too.
"""
from dataclasses import dataclass, fields
from math import hypot, inf, isfinite

import numpy as np

CLEAR = 'clear'
OBSTACLE = 'obstacle'
SCAN_BLIND = 'scan blind'
SCAN_STALE = 'scan stale'
NO_COMMAND = 'no command'
BAD_COMMAND = 'bad command'


@dataclass(frozen=True)
class StopZoneConfig:
    stop_distance_m: float = 0.22     # nothing may come closer than this while moving [m]
    reaction_time_s: float = 0.3      # scan period + command period + latency: braking margin = |v| * this [s]
    min_points: int = 3               # returns in the zone that stop the robot (single noisy beams do not)
    min_valid_fraction: float = 0.5   # below this fraction of valid beams along the motion the scan is blind
    laser_x: float = 0.0              # base_link -> laser (urdf/nao.urdf) [m, m, rad]
    laser_y: float = 0.0
    laser_yaw: float = 0.0

    def __post_init__(self):
        for field in fields(self):
            value = getattr(self, field.name)
            if field.type is int:
                if isinstance(value, bool) or not isinstance(value, int):
                    raise ValueError(f'{field.name} must be an integer, got {value!r}')
            elif isinstance(value, bool) or not isinstance(value, (int, float)) or not isfinite(value):
                raise ValueError(f'{field.name} must be a finite number, got {value!r}')
        if self.stop_distance_m <= 0.0:
            raise ValueError(f'stop_distance_m must be > 0, got {self.stop_distance_m!r}')
        if self.reaction_time_s < 0.0:
            raise ValueError(f'reaction_time_s must be >= 0, got {self.reaction_time_s!r}')
        if self.min_points < 1:
            raise ValueError(f'min_points must be >= 1, got {self.min_points!r}')
        if not 0.0 <= self.min_valid_fraction <= 1.0:
            raise ValueError(f'min_valid_fraction must lie in [0, 1], got {self.min_valid_fraction!r}')

    def reach(self, speed: float) -> float:
        """How far the zone reaches at this translation speed: stop distance + braking margin [m]."""
        return self.stop_distance_m + speed * self.reaction_time_s


@dataclass(frozen=True)
class ScanInBase:
    """One scan's beams in base_link: direction of each beam, its return (if any) and its validity."""
    directions: np.ndarray   # (N, 2) unit vectors of the beams
    points: np.ndarray       # (M, 2) the returns (finite ranges in [range_min, range_max])
    valid: np.ndarray        # (N,) bool: a return or +inf (REP 117); NaN, -inf, out of limits are not


def scan_in_base(ranges, angle_min, angle_increment, range_min, range_max, config: StopZoneConfig) -> ScanInBase:
    """A LaserScan's beams in base_link; ValueError if the message's geometry cannot be interpreted."""
    for name, value in (('angle_min', angle_min), ('angle_increment', angle_increment),
                        ('range_min', range_min), ('range_max', range_max)):
        if not isfinite(value):
            raise ValueError(f'{name} is {value!r}')
    if angle_increment == 0.0:
        raise ValueError('angle_increment is 0')
    if not 0.0 <= range_min < range_max:
        raise ValueError(f'range limits [{range_min!r}, {range_max!r}] are not 0 <= range_min < range_max')
    ranges = np.asarray(ranges, dtype=float)
    if ranges.size == 0:
        raise ValueError('no ranges')
    bearings = config.laser_yaw + angle_min + angle_increment * np.arange(ranges.size)
    directions = np.column_stack([np.cos(bearings), np.sin(bearings)])
    is_return = np.isfinite(ranges) & (ranges >= range_min) & (ranges <= range_max)
    valid = is_return | (ranges == np.inf)
    points = np.array([config.laser_x, config.laser_y]) + ranges[is_return, None] * directions[is_return]
    return ScanInBase(directions=directions, points=points, valid=valid)


@dataclass(frozen=True)
class Decision:
    stopped: bool
    reason: str               # CLEAR, OBSTACLE, SCAN_BLIND, SCAN_STALE, NO_COMMAND, BAD_COMMAND
    closest_m: float = inf    # nearest return inside the zone (inf when there is none) [m]
    points_in_zone: int = 0
    zone_length_m: float = 0.0  # the zone's reach along the motion (0: no zone) [m]
    valid_fraction: float = 1.0  # of the beams along the motion (1 when there is no motion)


def command_is_finite(command) -> bool:
    return bool(np.all(np.isfinite(np.asarray(command, dtype=float))))


def decide(vx: float, vy: float, scan: ScanInBase, config: StopZoneConfig) -> Decision:
    """The decision for a translation (vx, vy) in base_link [m/s] against one scan (both finite)."""
    speed = hypot(vx, vy)
    if speed == 0.0:
        return Decision(stopped=False, reason=CLEAR)
    velocity = np.array([vx, vy])
    reach = config.reach(speed)
    along = scan.directions @ velocity > 0.0
    valid_fraction = float(np.count_nonzero(scan.valid & along) / np.count_nonzero(along)) if along.any() else 0.0
    if valid_fraction < config.min_valid_fraction:
        return Decision(stopped=True, reason=SCAN_BLIND, zone_length_m=reach, valid_fraction=valid_fraction)
    distances = np.hypot(scan.points[:, 0], scan.points[:, 1])
    in_zone = (scan.points @ velocity > 0.0) & (distances <= reach)
    count = int(np.count_nonzero(in_zone))
    closest = float(distances[in_zone].min()) if count else inf
    stopped = count >= config.min_points
    return Decision(stopped=stopped, reason=OBSTACLE if stopped else CLEAR, closest_m=closest,
                    points_in_zone=count, zone_length_m=reach, valid_fraction=valid_fraction)


def combine(decisions) -> Decision:
    """One decision from several scans' (e.g. two publishers on /scan): any stop wins, an obstacle before
    a blind scan, the closest obstacle first; all clear gives the clear decision with the most in its zone."""
    return min(decisions, key=lambda d: (not d.stopped, d.reason != OBSTACLE, d.closest_m, -d.points_in_zone))
