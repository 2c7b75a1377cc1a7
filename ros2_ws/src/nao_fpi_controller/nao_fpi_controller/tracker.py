"""Path tracking: a desired pose on the path, feed-forward and PI^alpha correction.

In both references the command in base_link is a feed-forward velocity plus the
PI^alpha correction of e = x_D - x_R (paper Eq. 9), saturated to the NAO's
walking limits. When x_D has reached the last waypoint and the robot is within
the goal tolerance, the goal is reached (latched until the next path) and the
command is zero. The references differ in how x_D moves:

- 'time' (the paper's, used by scripts/fpi_noise.py): x_D(t) moves along the
  path at the walking speed. If the robot falls more than `max_lead_m` behind
  it (blocked, or slower than commanded), or its heading lags x_D's by more than
  `max_heading_lag_rad` (a 90 degree corner takes the NAO about 3 s to turn),
  x_D waits for it with zero feed-forward: a reference running ahead would make
  the robot cut across the path's corners, into the danger area. In missions
  the robot lags after every stop (the alert, a late pose), and x_D follows
  every cell edge of a checkerboard staircase at 0.1 m/s.
- 'progress' (the node's default): x_D is the robot's foot on the path (its
  projection, arc length s never decreasing and searched PROJECTION_WINDOW_M
  ahead, so a path that folds back is not short-cut), with the heading of the
  chord to the point `heading_lookahead_m` further on (turning starts before a
  corner; on a staircase it is the stairs' mean direction). The feed-forward
  walks toward the path point one cell (DIRECTION_LOOKAHEAD_M) ahead of the
  foot at the walking speed: along the path when on it, back onto it within
  about a cell when off it (with the fast forward axis: the PI^alpha lateral
  correction alone, on the 0.06 m/s sideways axis, let a robot 0.08 m off a
  diagonal segment drift onto an obstacle). It is expressed in base_link, so
  the NAO walks forward,
  sideways and turns at once (ALMotion.move(x, y, theta)); the speed is the
  largest up to walking_speed_mps whose forward and lateral components both fit
  the walking limits at the current heading error (walking sideways is slower:
  0.06 against 0.16 m/s), and slows to remaining / approach_time_s for the last
  metres. When the way on lies more than 90 degrees off the heading, the robot
  turns on the spot first: the head laser looks forward, and walking backward
  blind (0.08 m/s allowed) while turning round degraded FastSLAM on
  facing_away (RMSE 0.07-0.14 m against 0.02) and had the safety stop's scan
  blind along the motion. e has then no longitudinal part but at the path's end: the
  correction acts across the path and on the heading. Nothing waits, so the
  robot does not stop at corners. The goal is reached within the tolerance once
  the robot has settled: its translation command down to SETTLED_SPEED_MPS
  (the PI^alpha's kp e at 2.2 cm), or SETTLE_TIMEOUT_S inside it. Stopping at
  the first tick inside, as the time reference does, left the robot 4.7-5 cm
  from the goal by its own estimate in every bench run, and FastSLAM's end
  error of up to 0.1 m then put it outside the mission's 0.15 m truth
  tolerance in 1 of 20 paper missions.
"""
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .controller import (AXES, DEFAULT_MEMORY_S, DEFAULT_SAMPLE_TIME_S, PAPER_GAINS, AxisGains,
                         FractionalPIController)
from .limits import DEFAULT_WALKING_SPEED_MPS, NAO_WALK_LIMITS, WalkLimits

PATH_SPACING_M = 0.1
DEFAULT_RATE_HZ = 1.0 / DEFAULT_SAMPLE_TIME_S
DEFAULT_GOAL_TOLERANCE_M = 0.05
DEFAULT_MAX_LEAD_M = 0.15
DEFAULT_MAX_HEADING_LAG_RAD = 0.35
REFERENCES = ('time', 'progress')
DEFAULT_HEADING_LOOKAHEAD_M = 0.3
DIRECTION_LOOKAHEAD_M = PATH_SPACING_M
DEFAULT_APPROACH_TIME_S = 0.5
SETTLED_SPEED_MPS = 0.02
SETTLE_TIMEOUT_S = 2.0
PROJECTION_WINDOW_M = 0.5
"""How far ahead of its progress the robot's foot is searched [m]: several control periods at top speed, less
than the path's folds (a projection onto the whole path would jump across a U-shaped one)."""
MAX_LINE_LENGTH_M = 1000.0
"""Longest straight line the tracker lays out (10^4 waypoints): a goal 1e9 m away must not allocate gigabytes."""


def wrap_angle(angle):
    """Wrap angle(s) to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def validate_path(path, stamps=None) -> np.ndarray:
    """Return the path as a float (N, 2) or (N, 3) array without repeated consecutive points.

    Raises ValueError with the reason for an empty path, a wrong shape, a NaN or
    infinite value, stamps that decrease, or fewer than two distinct points.
    """
    points = np.asarray(path, dtype=float)
    if points.size == 0:
        raise ValueError('path is empty')
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise ValueError(f'path must have shape (N, 2) [x, y] or (N, 3) [x, y, yaw], got {points.shape}')
    bad = np.flatnonzero(~np.all(np.isfinite(points), axis=1))
    if bad.size:
        raise ValueError(f'path pose {bad[0]} is not finite: {points[bad[0]].tolist()}')
    if stamps is not None:
        stamps = np.asarray(stamps, dtype=float)
        if stamps.shape != (points.shape[0],) or not np.all(np.isfinite(stamps)):
            raise ValueError(f'stamps must be {points.shape[0]} finite times, got {stamps!r}')
        decreasing = np.flatnonzero(np.diff(stamps) < 0.0)
        if decreasing.size:
            k = decreasing[0]
            raise ValueError(f'path stamps are not monotonic: pose {k + 1} at {stamps[k + 1]} s '
                             f'comes before pose {k} at {stamps[k]} s')
    if points.shape[0] < 2:
        raise ValueError('path has a single pose; at least two are needed to define a direction')
    step = np.hypot(*np.diff(points[:, :2], axis=0).T)
    keep = np.concatenate(([True], step > 1e-9))
    points = points[keep]
    if points.shape[0] < 2:
        raise ValueError('path has zero length: all its poses are at the same position')
    return points


def straight_line_path(start, goal, spacing: float = PATH_SPACING_M) -> np.ndarray:
    """Return the (N, 2) straight line from start (x, y[, yaw]) to goal (x, y[, ...]), points <= spacing apart."""
    start_xy = np.asarray(start, dtype=float)[:2]
    goal_xy = np.asarray(goal, dtype=float)[:2]
    if start_xy.shape != (2,) or not np.all(np.isfinite(start_xy)):
        raise ValueError(f'start must hold a finite x and y, got {start!r}')
    if goal_xy.shape != (2,) or not np.all(np.isfinite(goal_xy)):
        raise ValueError(f'goal must hold a finite x and y, got {goal!r}')
    if not (np.isfinite(spacing) and spacing > 0.0):
        raise ValueError(f'spacing must be a finite number > 0 m, got {spacing!r}')
    distance = float(np.hypot(*(goal_xy - start_xy)))
    if distance < 1e-9:
        raise ValueError(f'start {start_xy.tolist()} and goal {goal_xy.tolist()} coincide: no line to follow')
    if distance > MAX_LINE_LENGTH_M:
        raise ValueError(f'the line from {start_xy.tolist()} to {goal_xy.tolist()} is {distance:.3g} m long, '
                         f'more than {MAX_LINE_LENGTH_M:g} m: refused (a typo, not a walk)')
    segments = int(np.ceil(distance / spacing - 1e-9))
    fractions = np.linspace(0.0, 1.0, segments + 1)[:, None]
    return start_xy + fractions * (goal_xy - start_xy)


class DesiredTrajectory:
    """The path as a function of arc length s: pose [x, y, yaw] and its derivative.

    Without yaw in the path, the waypoint heading is the mean direction of its two
    segments, so the heading turns smoothly along each segment instead of jumping
    at the 45/90 degree corners of a checkerboard path.
    """

    def __init__(self, path, speed: float):
        points = validate_path(path)
        if not (np.isfinite(speed) and speed > 0.0):
            raise ValueError(f'speed must be a finite number > 0 m/s, got {speed!r}')
        self.speed = float(speed)
        self.xy = points[:, :2]
        deltas = np.diff(self.xy, axis=0)
        self.segment_lengths = np.hypot(deltas[:, 0], deltas[:, 1])
        self.tangents = deltas / self.segment_lengths[:, None]
        self.arc = np.concatenate(([0.0], np.cumsum(self.segment_lengths)))
        if points.shape[1] == 3:
            self.yaws = wrap_angle(points[:, 2])
        else:
            directions = np.concatenate((self.tangents[:1], self.tangents[:-1] + self.tangents[1:], self.tangents[-1:]))
            # A U-turn has no mean direction: face the outgoing segment.
            opposite = np.hypot(directions[:, 0], directions[:, 1]) < 1e-9
            directions[opposite] = np.concatenate((self.tangents, self.tangents[-1:]))[opposite]
            self.yaws = np.arctan2(directions[:, 1], directions[:, 0])
        self.yaw_changes = wrap_angle(np.diff(self.yaws))

    @property
    def length(self) -> float:
        return float(self.arc[-1])

    @property
    def duration(self) -> float:
        return self.length / self.speed

    @property
    def goal(self) -> np.ndarray:
        return self.xy[-1]

    def point(self, s: float) -> np.ndarray:
        """The path's point [x, y] at arc length s (clamped to the path)."""
        return self.pose(s)[:2]

    def chord_heading(self, s: float, ahead: float) -> float:
        """Heading of the chord from the point at s to the point `ahead` further on (the last segment's at
        the end, where the chord vanishes)."""
        chord = self.point(s + ahead) - self.point(s)
        if np.hypot(*chord) < 1e-3:
            chord = self.tangents[-1]
        return float(np.arctan2(chord[1], chord[0]))

    def project(self, xy, s_from: float, window: float) -> float:
        """Arc length in [s_from, s_from + window] of the path point nearest to xy."""
        s_to = min(s_from + window, self.length)
        first = min(int(np.searchsorted(self.arc, s_from, side='right')) - 1, self.segment_lengths.size - 1)
        last = min(int(np.searchsorted(self.arc, s_to, side='right')) - 1, self.segment_lengths.size - 1)
        k = np.arange(first, last + 1)
        along = np.einsum('ij,ij->i', np.asarray(xy, dtype=float)[:2] - self.xy[k], self.tangents[k])
        s = np.clip(self.arc[k] + along, np.maximum(self.arc[k], s_from), np.minimum(self.arc[k + 1], s_to))
        feet = self.xy[k] + (s - self.arc[k])[:, None] * self.tangents[k]
        return float(s[np.argmin(np.hypot(*(feet - np.asarray(xy, dtype=float)[:2]).T))])

    def pose(self, s: float) -> np.ndarray:
        """Return the desired pose [x, y, yaw] at arc length s (clamped to the path)."""
        s = min(max(float(s), 0.0), self.length)
        k = min(int(np.searchsorted(self.arc, s, side='right')) - 1, self.segment_lengths.size - 1)
        along = s - self.arc[k]
        x, y = self.xy[k] + along * self.tangents[k]
        yaw = wrap_angle(self.yaws[k] + along / self.segment_lengths[k] * self.yaw_changes[k])
        return np.array([x, y, yaw])

    def velocity(self, s: float, period: float) -> np.ndarray:
        """Mean map-frame velocity [vx, vy, wz] of the desired pose over the next control period from s.

        A command held for one period (as /cmd_vel is) moves the robot by exactly the
        desired displacement; the instantaneous derivative would lag one period at
        every corner.
        """
        start, end = self.pose(s), self.pose(s + self.speed * period)
        return np.array([end[0] - start[0], end[1] - start[1], wrap_angle(end[2] - start[2])]) / period

    def body_velocity(self, s: float, period: float) -> np.ndarray:
        """Velocity [vx, vy, wz] in the desired pose's own frame: the open-loop plan with no pose feedback."""
        return to_robot_frame(self.velocity(s, period), self.pose(s)[2])


def to_robot_frame(map_vector, yaw: float) -> np.ndarray:
    """Rotate [x, y, angle] from the map frame into a frame with heading yaw (the angle is unchanged)."""
    c, s = np.cos(yaw), np.sin(yaw)
    x, y, angle = map_vector
    return np.array([c * x + s * y, -s * x + c * y, angle])


@dataclass(frozen=True)
class TrackerConfig:
    """Tracker settings; the defaults are the paper's gains and the NAO's walk."""

    rate_hz: float = DEFAULT_RATE_HZ
    walking_speed_mps: float = DEFAULT_WALKING_SPEED_MPS
    goal_tolerance_m: float = DEFAULT_GOAL_TOLERANCE_M
    gains: Sequence[AxisGains] = (PAPER_GAINS,) * len(AXES)
    memory_s: float = DEFAULT_MEMORY_S
    limits: WalkLimits = NAO_WALK_LIMITS
    max_lead_m: float = DEFAULT_MAX_LEAD_M
    max_heading_lag_rad: float = DEFAULT_MAX_HEADING_LAG_RAD
    reference: str = 'time'
    heading_lookahead_m: float = DEFAULT_HEADING_LOOKAHEAD_M
    approach_time_s: float = DEFAULT_APPROACH_TIME_S

    def __post_init__(self):
        if self.reference not in REFERENCES:
            raise ValueError(f'reference must be one of {", ".join(REFERENCES)}, got {self.reference!r}')
        for name, may_be_infinite in (('rate_hz', False), ('memory_s', False), ('goal_tolerance_m', False),
                                      ('max_lead_m', True), ('max_heading_lag_rad', True),
                                      ('heading_lookahead_m', False), ('approach_time_s', False)):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0.0
                    or (value == np.inf and not may_be_infinite)):
                raise ValueError(f'{name} must be a {"" if may_be_infinite else "finite "}number > 0, got {value!r}')
        self.limits.clamp_walking_speed(self.walking_speed_mps)

    @property
    def memory_length(self) -> int:
        """The GL memory window in samples at the control rate (at least one)."""
        return max(1, round(self.memory_s * self.rate_hz))


@dataclass(frozen=True)
class TrackingCommand:
    """One tracker step: what goes on /cmd_vel and what goes on /fpi/error."""

    vx: float
    vy: float
    wz: float
    longitudinal_error: float
    lateral_error: float
    heading_error: float
    position_error: float
    desired_pose: np.ndarray
    correction: np.ndarray
    goal_reached: bool

    @property
    def velocity(self) -> np.ndarray:
        return np.array([self.vx, self.vy, self.wz])


class PathTracker:
    """Follows one path at a time; call set_path when a path arrives, update at the control rate."""

    def __init__(self, config: TrackerConfig = TrackerConfig()):
        self.trajectory = None
        self._progress = 0.0
        self._last_time = None
        self._goal_reached = False
        self._inside_since = None   # when the robot came within the goal tolerance (progress: it then settles)
        self.reconfigure(config)

    def reconfigure(self, config: TrackerConfig) -> None:
        """Gains, limits and speed from now on: the path and the progress along it are kept, the PI^alpha
        memory restarts (its history was summed with the old gains)."""
        self.config = config
        self.speed = config.limits.clamp_walking_speed(config.walking_speed_mps)
        self.controller = FractionalPIController(
            config.gains, 1.0 / config.rate_hz, config.memory_length,
            output_lower=config.limits.lower, output_upper=config.limits.upper)
        if self.trajectory is not None:
            self.trajectory = DesiredTrajectory(self.trajectory.xy, self.speed)

    @property
    def has_path(self) -> bool:
        return self.trajectory is not None

    @property
    def goal_reached(self) -> bool:
        return self._goal_reached

    def set_path(self, path, t: float, stamps=None) -> None:
        """Start following a new path at time t [s]: the desired pose restarts at its first point."""
        if not np.isfinite(t):
            raise ValueError(f't must be a finite time in seconds, got {t!r}')
        self.trajectory = DesiredTrajectory(validate_path(path, stamps), self.speed)
        self.controller.reset()
        self._progress = 0.0
        self._last_time = float(t)
        self._goal_reached = False
        self._inside_since = None

    def clear(self) -> None:
        """Drop the path (the robot holds still until the next one)."""
        self.trajectory = None
        self.controller.reset()
        self._goal_reached = False
        self._inside_since = None

    def update(self, pose, t: float) -> TrackingCommand:
        """Return the command for the robot at pose (x, y, yaw) in the map frame at time t [s]."""
        if self.trajectory is None:
            raise RuntimeError('no path to track: call set_path first')
        pose = np.asarray(pose, dtype=float)
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            raise ValueError(f'pose must be three finite values (x, y, yaw), got {pose!r}')
        if not np.isfinite(t) or t < self._last_time:
            raise ValueError(f't must be a finite time not before the previous update ({self._last_time} s), got {t!r}')
        elapsed = t - self._last_time
        self._last_time = float(t)
        if self.config.reference == 'progress':
            desired, feedforward = self._follow_progress(pose)
        else:
            desired, feedforward = self._follow_time(pose, elapsed)
        difference = np.array([desired[0] - pose[0], desired[1] - pose[1], wrap_angle(desired[2] - pose[2])])
        error = to_robot_frame(difference, pose[2])
        position_error = float(np.hypot(difference[0], difference[1]))
        finished = self._progress >= self.trajectory.length - 1e-9
        inside = finished and position_error <= self.config.goal_tolerance_m
        self._inside_since = (self._inside_since if self._inside_since is not None else t) if inside else None
        if not self._goal_reached:
            command, correction = self.controller.step(error, feedforward)
            settled = (self.config.reference == 'time' or np.hypot(command[0], command[1]) <= SETTLED_SPEED_MPS
                       or t - self._inside_since >= SETTLE_TIMEOUT_S) if inside else False
            if settled:
                self.controller.reset()
                self._goal_reached = True
        if self._goal_reached:
            command, correction = np.zeros(3), np.zeros(3)
        return TrackingCommand(
            vx=float(command[0]), vy=float(command[1]), wz=float(command[2]),
            longitudinal_error=float(error[0]), lateral_error=float(error[1]), heading_error=float(error[2]),
            position_error=position_error, desired_pose=desired, correction=correction,
            goal_reached=self._goal_reached)

    def _follow_time(self, pose, elapsed):
        """The paper's x_D(t) (module docstring): the desired pose and the base_link feed-forward."""
        reference = self.trajectory.pose(self._progress)
        waiting = (np.hypot(*(reference[:2] - pose[:2])) > self.config.max_lead_m
                   or abs(wrap_angle(reference[2] - pose[2])) > self.config.max_heading_lag_rad)
        if not (waiting or self._goal_reached):
            self._progress = min(self._progress + self.speed * elapsed, self.trajectory.length)
        desired = self.trajectory.pose(self._progress)
        map_velocity = np.zeros(3) if waiting else self.trajectory.velocity(self._progress, self.controller.sample_time)
        return desired, to_robot_frame(map_velocity, pose[2])

    def _follow_progress(self, pose):
        """x_D at the robot's foot on the path (module docstring): the desired pose and the feed-forward."""
        trajectory, config = self.trajectory, self.config
        if not self._goal_reached:
            self._progress = trajectory.project(pose[:2], self._progress, PROJECTION_WINDOW_M)
        s, period = self._progress, self.controller.sample_time
        if trajectory.length - s <= config.goal_tolerance_m:
            s = self._progress = trajectory.length  # the last centimetres: x_D is the goal itself
        heading = trajectory.chord_heading(s, config.heading_lookahead_m)
        desired = np.append(trajectory.point(s), heading)
        towards = trajectory.point(s + DIRECTION_LOOKAHEAD_M) - pose[:2]
        direction = (float(np.arctan2(towards[1], towards[0])) if np.hypot(*towards) > 1e-3
                     else trajectory.chord_heading(s, DIRECTION_LOOKAHEAD_M))
        speed = min(self.speed, (trajectory.length - s) / config.approach_time_s)
        off_heading = wrap_angle(direction - pose[2])
        along, across = np.cos(off_heading), np.sin(off_heading)
        limits = config.limits
        if along > 1e-9:
            speed = min(speed, limits.max_forward_mps / along)
        elif along < -1e-9:
            speed = 0.0  # the way on lies behind the robot's side: turn on the spot first (module docstring)
        if abs(across) > 1e-9:
            speed = min(speed, limits.max_lateral_mps / abs(across))
        turn_rate = wrap_angle(trajectory.chord_heading(s + speed * period, config.heading_lookahead_m)
                               - heading) / period
        return desired, np.array([speed * along, speed * across, turn_rate])
