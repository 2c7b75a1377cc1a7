"""Where a moving obstacle is at sim time t: constant speed along a waypoint polyline.

Plain numpy, no physics engine and no ROS, so that the simulator, the scenario
geometry helpers (clearance at time t) and the evaluation scripts all use the
same motion:

- before `start_delay` (s of sim time) the obstacle stands at waypoint 0;
- then it walks at `speed` (m/s) along the polyline, turning on the spot at
  each waypoint (no rounding, no acceleration);
- `loop`: waypoint 0 -> 1 -> ... -> last -> back to waypoint 0 along the
  closing segment, and again (a closed route; with two waypoints it is the
  same path as pingpong);
- `pingpong`: waypoint 0 -> ... -> last -> ... -> 0, and again (the route
  walked back the same way).

t is the time on the moving obstacles' clock, in seconds of sim time: the
simulator starts that clock at the robot's first step (simulation.py,
SimStatus.obstacle_clock_start), so t = sim time - obstacle_clock_start and
t = 0 before it. The pose depends on nothing else. Every function takes a
scalar t or an array of times (any shape; positions get a trailing axis of 2).
"""
from dataclasses import dataclass
import math

import numpy as np

MODES = ('loop', 'pingpong')
MAX_SPEED_M_S = 1.5
"""A brisk human walk; above it the 10 Hz laser sees a body jump more than 0.15 m between scans."""


@dataclass(frozen=True)
class Motion:
    """A waypoint route (world frame, m), a speed (m/s), a mode and a start delay (s on the obstacles' clock)."""

    waypoints: tuple[tuple[float, float], ...]
    speed: float
    mode: str
    start_delay: float = 0.0

    def __post_init__(self):
        points = np.asarray(self.waypoints, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
            raise ValueError(f'waypoints must be at least two (x, y) pairs, got {self.waypoints!r}')
        if not np.all(np.isfinite(points)):
            raise ValueError(f'waypoints must be finite, got {self.waypoints!r}')
        if not (isinstance(self.speed, (int, float)) and math.isfinite(self.speed)
                and 0.0 < self.speed <= MAX_SPEED_M_S):
            raise ValueError(f'speed must be a number > 0 and <= {MAX_SPEED_M_S} m/s, got {self.speed!r}')
        if self.mode not in MODES:
            raise ValueError(f'mode must be one of {list(MODES)}, got {self.mode!r}')
        if not (isinstance(self.start_delay, (int, float)) and math.isfinite(self.start_delay)
                and self.start_delay >= 0.0):
            raise ValueError(f'start_delay must be a finite number >= 0, got {self.start_delay!r}')
        route = self._route_points(points)
        lengths = np.hypot(*np.diff(route, axis=0).T)
        if lengths.sum() <= 0.0:
            raise ValueError(f'waypoints must not all be the same point, got {self.waypoints!r}')
        object.__setattr__(self, '_route', route)
        object.__setattr__(self, '_cumulative', np.concatenate([[0.0], np.cumsum(lengths)]))

    def _route_points(self, points: np.ndarray) -> np.ndarray:
        """The vertices of one period of the route, first vertex repeated at the end."""
        if self.mode == 'loop':
            return np.vstack([points, points[:1]])
        return np.vstack([points, points[-2::-1]])

    @property
    def period_length(self) -> float:
        """Metres walked in one period of the route (loop: perimeter; pingpong: twice the polyline)."""
        return float(self._cumulative[-1])

    @property
    def period(self) -> float:
        """Seconds of one period of the route once walking."""
        return self.period_length / self.speed

    def travelled(self, t) -> np.ndarray:
        """Metres walked since start_delay at time(s) t (0 before it)."""
        t = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t)):
            raise ValueError('t must be finite')
        return self.speed * np.maximum(t - self.start_delay, 0.0)

    def _segment(self, t):
        """Index of the route segment and the metres into it, at time(s) t."""
        along = np.mod(self.travelled(t), self.period_length)
        index = np.searchsorted(self._cumulative, along, side='right') - 1
        index = np.clip(index, 0, len(self._cumulative) - 2)
        return index, along - self._cumulative[index]

    def position(self, t) -> np.ndarray:
        """(x, y) at time(s) t: shape (2,) for a scalar, t.shape + (2,) for an array."""
        index, into = self._segment(t)
        begin, end = self._route[index], self._route[index + 1]
        length = self._cumulative[index + 1] - self._cumulative[index]
        with np.errstate(divide='ignore', invalid='ignore'):
            fraction = np.where(length > 0.0, into / np.where(length > 0.0, length, 1.0), 0.0)
        return begin + fraction[..., None] * (end - begin)

    def velocity(self, t) -> np.ndarray:
        """(vx, vy) at time(s) t: zero before start_delay, else speed along the current segment."""
        index, _ = self._segment(t)
        delta = self._route[index + 1] - self._route[index]
        length = np.hypot(delta[..., 0], delta[..., 1])
        with np.errstate(divide='ignore', invalid='ignore'):
            direction = np.where(length[..., None] > 0.0, delta / np.where(length > 0.0, length, 1.0)[..., None],
                                 0.0)
        moving = np.asarray(t, dtype=float) > self.start_delay
        return np.where(moving[..., None], self.speed * direction, 0.0)


def clock_time(sim_time, clock_start: float) -> np.ndarray:
    """Time(s) on the obstacles' clock for /clock sim time(s), given SimStatus.obstacle_clock_start.

    0 before the clock started and while it has not (clock_start NaN): the obstacles stand at waypoint 0.
    What an evaluation passes as t to Scenario.clearance for a true path stamped in sim time.
    """
    sim_time = np.asarray(sim_time, dtype=float)
    if clock_start is None or math.isnan(clock_start):
        return np.zeros_like(sim_time)
    return np.maximum(sim_time - clock_start, 0.0)
