"""Scenario files: the room the simulator builds and the planner experiments use.

One YAML file describes a start pose, a goal, the static obstacles in the way
(cylinders and boxes, which FastSLAM may also use as landmarks) and landmark
poles that are not in the way. Everything is in the `map` frame (REP 103:
x forward from the start, y left, yaw in radians). The file is validated on
load so that a typo fails with the file, the field and the expected value
instead of producing a silently different room:

    name: paper_two_obstacles
    description: free text (optional)
    start: {x: 0.0, y: 0.0, yaw: 0.0}          # yaw optional, default 0
    goal: {x: 2.0, y: 0.0}
    obstacles:
      - {shape: cylinder, x: 0.6, y: 0.0, radius: 0.05, height: 0.6, landmark: true}
      - {shape: box, x: 1.2, y: -0.3, size: [0.1, 0.2, 0.6], yaw: 0.0, landmark: true}
      - {shape: cylinder, radius: 0.25, height: 1.7,   # a moving obstacle: no x, y (it starts at waypoint 0)
         motion: {waypoints: [[1.2, -1.5], [1.2, 1.5]], speed: 0.3, mode: pingpong, start_delay: 4.0}}
    landmarks:                                  # optional, default none
      - {x: 1.6, y: 1.0, radius: 0.04, height: 1.0}   # height optional
    motion_noise_q: 0.02                        # optional, default 0.02
    expected: reached                           # optional: reached (default) | unreachable, the honest end
                                                # a mission on this room must come to (tests and the bench)

A moving obstacle (`motion`, see motion.py) walks at `speed` m/s (> 0, at
most 1.5) along two or more `waypoints` in `mode` loop or pingpong, standing
at waypoint 0 until `start_delay` s (default 0) on the obstacles' clock, which
the simulator starts at the robot's first step (simulation.py). It has no x, y of
its own (waypoint 0 is where it stands), keeps its yaw (it translates), and is
never a landmark (`landmark` may be left out; true is refused). Every
waypoint must keep the obstacle clear of the robot's footprint at the start
and at the goal (the route between waypoints may cross them).

The geometry helpers (`surface_points`, `clearance`, `ray_ranges`) are plain
2-D numpy so that tests and experiment scripts can reason about a scenario
without a physics engine; all shapes are treated as vertical prisms. Each
takes a time `t` for the moving obstacles, in seconds on the obstacles' clock
(t = /clock sim time - SimStatus.obstacle_clock_start; 0 before that clock
starts); the default t = 0.0 is the room as the simulator builds it and keeps
it until the robot's first step (moving obstacles at waypoint 0), so callers
that pass no time are unchanged on static rooms and see that snapshot on
moving ones. `clearance` also takes one time per point (an array of shape
(N,)): the clearance of a true path sampled at times t_i against the
obstacles where they were at t_i (what an evaluation of a run needs).
"""
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import yaml

from nao_foql_sim.motion import MAX_SPEED_M_S, MODES as MOTION_MODES, Motion
from nao_foql_sim.share import share_dir

ROBOT_FOOTPRINT_RADIUS_M = 0.15
"""Half of NAO's shoulder width (~0.3 m): no obstacle may come closer than this to the start or the goal."""

DEFAULT_POLE_HEIGHT_M = 1.0
"""Landmark poles stand above the head laser plane (0.58 m, urdf/nao.urdf) unless a file says otherwise."""

DEFAULT_MOTION_NOISE_Q = 0.02
"""The paper's q of the motion model (Eq. 1), per 0.1 m of travel (see motion_model.py)."""

SHAPES = ('cylinder', 'box')
OUTCOMES = ('reached', 'unreachable')


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the file and the field."""


@dataclass(frozen=True)
class Pose2D:
    x: float
    y: float
    yaw: float = 0.0


@dataclass(frozen=True)
class Obstacle:
    """An obstacle: a vertical cylinder (radius, height) or a box (size = (sx, sy, sz), height = sz, yaw about z).

    With `motion` it moves (never a landmark); (x, y) is then its waypoint 0, where it stands at t = 0.
    """
    shape: str
    x: float
    y: float
    height: float
    landmark: bool
    radius: float | None = None
    size: tuple[float, float, float] | None = None
    yaw: float = 0.0
    motion: Motion | None = None

    @property
    def moving(self) -> bool:
        return self.motion is not None

    def position(self, t=0.0) -> np.ndarray:
        """Centre (x, y) at time(s) t on the obstacles' clock: shape (2,) for a scalar, t.shape + (2,) for an array."""
        if self.motion is None:
            return np.broadcast_to(np.array([self.x, self.y]), np.shape(t) + (2,))
        return self.motion.position(t)


@dataclass(frozen=True)
class Pole:
    """A landmark pole off the robot's way."""
    x: float
    y: float
    radius: float
    height: float = DEFAULT_POLE_HEIGHT_M


@dataclass(frozen=True)
class Scenario:
    name: str
    start: Pose2D
    goal: tuple[float, float]
    obstacles: tuple[Obstacle, ...]
    landmarks: tuple[Pole, ...]
    motion_noise_q: float
    source: Path | None = None
    expected: str = 'reached'

    @property
    def moving_obstacles(self) -> tuple[Obstacle, ...]:
        return tuple(o for o in self.obstacles if o.moving)

    def _circles(self, t=0.0) -> list[tuple[np.ndarray, float]]:
        """(centre, radius) of the cylinders and the poles at time(s) t: centre (2,) or t.shape + (2,)."""
        circles = [(o.position(t), o.radius) for o in self.obstacles if o.shape == 'cylinder']
        return circles + [(np.array([p.x, p.y]), p.radius) for p in self.landmarks]

    def _boxes(self, t=0.0) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """(centre, half extents (2,), yaw) of the boxes at time(s) t."""
        return [(o.position(t), np.array(o.size[:2]) / 2, o.yaw) for o in self.obstacles if o.shape == 'box']

    def surface_points(self, spacing: float = 0.01, t: float = 0.0) -> np.ndarray:
        """Outline points (N,2) of every obstacle and pole at time t (obstacles' clock), about `spacing` apart.

        This is what a laser looking from all sides would return; the planner
        experiments use it as the conservative obstacle point set.
        """
        if not (math.isfinite(spacing) and spacing > 0):
            raise ValueError(f'spacing must be a finite number > 0, got {spacing!r}')
        t = _scalar_time(t)
        outlines = [np.empty((0, 2))]
        for centre, radius in self._circles(t):
            count = max(8, math.ceil(2 * math.pi * radius / spacing))
            angles = np.linspace(0.0, 2 * math.pi, count, endpoint=False)
            outlines.append(centre + radius * np.column_stack([np.cos(angles), np.sin(angles)]))
        for centre, (hx, hy), yaw in self._boxes(t):
            corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
            edges = []
            for begin, end in zip(corners, np.roll(corners, -1, axis=0)):
                count = max(1, math.ceil(np.linalg.norm(end - begin) / spacing))
                fractions = np.arange(count)[:, None] / count
                edges.append(begin + fractions * (end - begin))
            rotation = _rotation(yaw)
            outlines.append(centre + np.vstack(edges) @ rotation.T)
        return np.vstack(outlines)

    def clearance(self, points: np.ndarray, t=0.0) -> np.ndarray:
        """Distance (N,) from each (x, y) to the nearest obstacle or pole surface; negative inside one.

        t: the time (obstacles' clock) of every point (a number), or of each point (shape (N,)): the
        moving obstacles are placed where they were at that time.
        """
        points = np.asarray(points, dtype=float)
        if points.ndim == 1:
            points = points[None, :]
        if points.ndim != 2 or points.shape[1] != 2:
            raise ValueError(f'points must have shape (N, 2), got {points.shape}')
        if not np.all(np.isfinite(points)):
            raise ValueError('points must be finite, got NaN or infinite coordinates')
        t = np.asarray(t, dtype=float)
        if t.ndim > 1 or (t.ndim == 1 and len(t) != len(points)):
            raise ValueError(f't must be a number or have shape ({len(points)},), got shape {t.shape}')
        if not np.all(np.isfinite(t)):
            raise ValueError('t must be finite')
        nearest = np.full(len(points), np.inf)
        for centre, radius in self._circles(t):
            nearest = np.minimum(nearest, np.linalg.norm(points - centre, axis=-1) - radius)
        for centre, half, yaw in self._boxes(t):
            local = (points - centre) @ _rotation(yaw)
            excess = np.abs(local) - half
            outside = np.linalg.norm(np.maximum(excess, 0.0), axis=1)
            inside = np.minimum(excess.max(axis=1), 0.0)
            nearest = np.minimum(nearest, outside + inside)
        return nearest

    def encloses(self, point_xyz, t=0.0) -> bool:
        """Whether the point (x, y, z) lies inside an obstacle or a pole (all stand on the floor) at time t."""
        x, y, z = (float(value) for value in point_xyz)
        taller = replace(self, obstacles=tuple(o for o in self.obstacles if z < o.height),
                         landmarks=tuple(p for p in self.landmarks if z < p.height))
        return bool(taller.clearance(np.array([[x, y]]), t)[0] < 0.0)

    def ray_ranges(self, origin: tuple[float, float], angles: np.ndarray, max_range: float,
                   t: float = 0.0) -> np.ndarray:
        """Range (N,) along each ray from `origin` at map-frame `angles` to the first surface at time t (obstacles' clock),
        +inf if none within max_range.

        An analytic 2-D ray cast (the simulator's laser uses pybullet); the
        experiment scripts use it to know which points a laser would return.
        """
        origin = np.asarray(origin, dtype=float)
        angles = np.asarray(angles, dtype=float)
        t = _scalar_time(t)
        directions = np.column_stack([np.cos(angles), np.sin(angles)])
        hits = np.full(len(angles), np.inf)
        for centre, radius in self._circles(t):
            offset = origin - centre
            half_b = directions @ offset
            discriminant = half_b ** 2 - (offset @ offset - radius ** 2)
            root = np.sqrt(np.maximum(discriminant, 0.0))
            entry = np.where(-half_b - root >= 0.0, -half_b - root, -half_b + root)
            valid = (discriminant >= 0.0) & (entry >= 0.0)
            hits = np.where(valid, np.minimum(hits, entry), hits)
        for centre, half, yaw in self._boxes(t):
            rotation = _rotation(yaw)
            local_origin = (origin - centre) @ rotation
            local_directions = directions @ rotation
            with np.errstate(divide='ignore', invalid='ignore'):
                inverse = 1.0 / local_directions
                near = (-half - local_origin) * inverse
                far = (half - local_origin) * inverse
            t_enter = np.nanmax(np.minimum(near, far), axis=1)
            t_exit = np.nanmin(np.maximum(near, far), axis=1)
            entry = np.where(t_enter >= 0.0, t_enter, t_exit)
            valid = (t_enter <= t_exit) & (t_exit >= 0.0)
            hits = np.where(valid, np.minimum(hits, entry), hits)
        return np.where(hits <= max_range, hits, np.inf)


def _scalar_time(t) -> float:
    if isinstance(t, bool) or not isinstance(t, (int, float, np.floating, np.integer)) or not math.isfinite(t):
        raise ValueError(f"t must be a finite number (s on the obstacles' clock), got {t!r}")
    return float(t)


def _rotation(yaw: float) -> np.ndarray:
    cos, sin = math.cos(yaw), math.sin(yaw)
    return np.array([[cos, -sin], [sin, cos]])


def shipped_scenarios() -> list[str]:
    """Names of the scenario files shipped with nao_foql_sim."""
    return sorted(path.stem for path in (share_dir() / 'scenarios').glob('*.yaml'))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a shipped scenario by name ('paper_two_obstacles') or a YAML file by path."""
    path = _resolve(name_or_path)
    try:
        document = yaml.safe_load(path.read_text())
    except OSError as error:
        raise ScenarioError(f'{path}: cannot read the file ({error})') from error
    except yaml.YAMLError as error:
        raise ScenarioError(f'{path}: not valid YAML ({error})') from error
    return _Parser(path).scenario(document)


def _resolve(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or '/' in text or text.endswith(('.yaml', '.yml')):
        path = Path(name_or_path)
        if not path.is_file():
            raise ScenarioError(f'{path}: no such scenario file')
        return path
    path = share_dir() / 'scenarios' / f'{text}.yaml'
    if not path.is_file():
        raise ScenarioError(f'{text!r} is not a shipped scenario; expected one of {shipped_scenarios()} or a path to a .yaml file')
    return path


class _Parser:
    """Turns the YAML document into a Scenario, naming the file and field of the first problem."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, field: str, value, expected: str):
        raise ScenarioError(f'{self.path}: field {field!r}: got {value!r}, expected {expected}')

    def mapping(self, value, field: str, required: set[str], optional: set[str]) -> dict:
        if not isinstance(value, dict):
            self.fail(field, value, 'a mapping')
        unknown = sorted(set(value) - required - optional, key=str)
        if unknown:
            name = f'{field}.{unknown[0]}' if field else unknown[0]
            raise ScenarioError(f'{self.path}: field {name!r} is unknown; expected only {sorted(required | optional)}')
        missing = sorted(required - set(value))
        if missing:
            name = f'{field}.{missing[0]}' if field else missing[0]
            raise ScenarioError(f'{self.path}: field {name!r} is missing; it is required')
        return value

    def number(self, value, field: str, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(field, value, 'a number')
        if not math.isfinite(value):
            self.fail(field, value, 'a finite number')
        if positive and value <= 0:
            self.fail(field, value, 'a number > 0')
        return float(value)

    def boolean(self, value, field: str) -> bool:
        if not isinstance(value, bool):
            self.fail(field, value, 'true or false')
        return value

    def scenario(self, document) -> Scenario:
        top = self.mapping(document, '', {'name', 'start', 'goal', 'obstacles'},
                           {'description', 'landmarks', 'motion_noise_q', 'expected'})
        name = top['name']
        if not isinstance(name, str) or not name.strip():
            self.fail('name', name, 'a non-empty string')
        if 'description' in top and not isinstance(top['description'], str):
            self.fail('description', top['description'], 'a string')
        start_fields = self.mapping(top['start'], 'start', {'x', 'y'}, {'yaw'})
        start = Pose2D(self.number(start_fields['x'], 'start.x'), self.number(start_fields['y'], 'start.y'),
                       self.number(start_fields.get('yaw', 0.0), 'start.yaw'))
        goal_fields = self.mapping(top['goal'], 'goal', {'x', 'y'}, set())
        goal = (self.number(goal_fields['x'], 'goal.x'), self.number(goal_fields['y'], 'goal.y'))
        if not isinstance(top['obstacles'], list):
            self.fail('obstacles', top['obstacles'], 'a list of obstacles')
        obstacles = tuple(self.obstacle(item, f'obstacles[{index}]') for index, item in enumerate(top['obstacles']))
        landmarks_list = top.get('landmarks', [])
        if not isinstance(landmarks_list, list):
            self.fail('landmarks', landmarks_list, 'a list of poles')
        landmarks = tuple(self.pole(item, f'landmarks[{index}]') for index, item in enumerate(landmarks_list))
        q = top.get('motion_noise_q', DEFAULT_MOTION_NOISE_Q)
        q = self.number(q, 'motion_noise_q')
        if q < 0:
            self.fail('motion_noise_q', q, 'a number >= 0')
        expected = top.get('expected', 'reached')
        if expected not in OUTCOMES:
            self.fail('expected', expected, f'one of {list(OUTCOMES)}')
        scenario = Scenario(name=name, start=start, goal=goal, obstacles=obstacles, landmarks=landmarks,
                            motion_noise_q=q, source=self.path, expected=expected)
        self.check_free(scenario, obstacles, landmarks)
        return scenario

    def obstacle(self, value, field: str) -> Obstacle:
        if not isinstance(value, dict):
            self.fail(field, value, 'a mapping')
        shape = value.get('shape')
        if shape not in SHAPES:
            self.fail(f'{field}.shape', shape, f'one of {list(SHAPES)}')
        moving = 'motion' in value
        if moving:
            for name in ('x', 'y'):
                if name in value:
                    raise ScenarioError(f"{self.path}: field '{field}.{name}' is not allowed with motion: a moving "
                                        f"obstacle starts at motion.waypoints[0]; leave x and y out")
            common, optional = {'shape', 'motion'}, {'landmark'}
        else:
            common, optional = {'shape', 'x', 'y', 'landmark'}, set()
        if shape == 'cylinder':
            fields = self.mapping(value, field, common | {'radius', 'height'}, optional)
            radius, size, yaw = self.number(fields['radius'], f'{field}.radius', positive=True), None, 0.0
            height = self.number(fields['height'], f'{field}.height', positive=True)
        else:
            fields = self.mapping(value, field, common | {'size'}, optional | {'yaw'})
            raw = fields['size']
            if not isinstance(raw, list) or len(raw) != 3:
                self.fail(f'{field}.size', raw, 'a list [sx, sy, sz] of three numbers > 0')
            size = tuple(self.number(s, f'{field}.size[{i}]', positive=True) for i, s in enumerate(raw))
            radius, yaw, height = None, self.number(fields.get('yaw', 0.0), f'{field}.yaw'), size[2]
        if moving:
            motion = self.motion(fields['motion'], f'{field}.motion')
            landmark = self.boolean(fields.get('landmark', False), f'{field}.landmark')
            if landmark:
                self.fail(f'{field}.landmark', landmark, 'false or left out: a moving obstacle is never a landmark')
            x, y = motion.waypoints[0]
        else:
            motion = None
            landmark = self.boolean(fields['landmark'], f'{field}.landmark')
            x, y = self.number(fields['x'], f'{field}.x'), self.number(fields['y'], f'{field}.y')
        return Obstacle(shape=shape, x=x, y=y, height=height, landmark=landmark, radius=radius, size=size, yaw=yaw,
                        motion=motion)

    def motion(self, value, field: str) -> Motion:
        fields = self.mapping(value, field, {'waypoints', 'speed', 'mode'}, {'start_delay'})
        raw = fields['waypoints']
        if not isinstance(raw, list) or len(raw) < 2:
            self.fail(f'{field}.waypoints', raw, 'a list of at least two waypoints [x, y]')
        waypoints = []
        for index, point in enumerate(raw):
            name = f'{field}.waypoints[{index}]'
            if not isinstance(point, list) or len(point) != 2:
                self.fail(name, point, 'a waypoint [x, y] of two numbers')
            waypoints.append((self.number(point[0], f'{name}[0]'), self.number(point[1], f'{name}[1]')))
        if all(point == waypoints[0] for point in waypoints):
            self.fail(f'{field}.waypoints', raw, 'waypoints that are not all the same point')
        speed = self.number(fields['speed'], f'{field}.speed')
        if not 0.0 < speed <= MAX_SPEED_M_S:
            self.fail(f'{field}.speed', fields['speed'], f'a speed > 0 and <= {MAX_SPEED_M_S} m/s')
        mode = fields['mode']
        if mode not in MOTION_MODES:
            self.fail(f'{field}.mode', mode, f'one of {list(MOTION_MODES)}')
        delay = self.number(fields.get('start_delay', 0.0), f'{field}.start_delay')
        if delay < 0.0:
            self.fail(f'{field}.start_delay', fields['start_delay'], 'a number of seconds >= 0')
        return Motion(waypoints=tuple(waypoints), speed=speed, mode=mode, start_delay=delay)

    def pole(self, value, field: str) -> Pole:
        fields = self.mapping(value, field, {'x', 'y', 'radius'}, {'height'})
        return Pole(x=self.number(fields['x'], f'{field}.x'), y=self.number(fields['y'], f'{field}.y'),
                    radius=self.number(fields['radius'], f'{field}.radius', positive=True),
                    height=self.number(fields.get('height', DEFAULT_POLE_HEIGHT_M), f'{field}.height', positive=True))

    def check_free(self, scenario: Scenario, obstacles: tuple[Obstacle, ...], landmarks: tuple[Pole, ...]):
        """No obstacle or pole may overlap the robot's footprint at the start or at the goal.

        A moving obstacle is checked at each of its waypoints (where it stands or turns); the route between
        them may cross the start or the goal.
        """
        places = {'start': (scenario.start.x, scenario.start.y), 'goal': scenario.goal}
        items = []
        for i, o in enumerate(obstacles):
            if o.moving:
                items += [(f'obstacles[{i}].motion.waypoints[{j}]', replace(o, x=wx, y=wy, motion=None))
                          for j, (wx, wy) in enumerate(o.motion.waypoints)]
            else:
                items.append((f'obstacles[{i}]', o))
        items += [(f'landmarks[{i}]', p) for i, p in enumerate(landmarks)]
        for field, item in items:
            alone = Scenario(name='', start=scenario.start, goal=scenario.goal,
                             obstacles=(item,) if isinstance(item, Obstacle) else (),
                             landmarks=(item,) if isinstance(item, Pole) else (), motion_noise_q=0.0)
            for place, xy in places.items():
                gap = float(alone.clearance(np.array([xy]))[0])
                if gap < ROBOT_FOOTPRINT_RADIUS_M:
                    self.fail(field, {'x': item.x, 'y': item.y},
                              f'an obstacle at least {ROBOT_FOOTPRINT_RADIUS_M} m (the robot footprint radius) '
                              f'from the {place} {xy}, but its surface is {gap:.3f} m away')
