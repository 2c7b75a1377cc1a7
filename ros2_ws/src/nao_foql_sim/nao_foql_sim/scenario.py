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
    landmarks:                                  # optional, default none
      - {x: 1.6, y: 1.0, radius: 0.04, height: 1.0}   # height optional
    motion_noise_q: 0.02                        # optional, default 0.02
    expected: reached                           # optional: reached (default) | unreachable, the honest end
                                                # a mission on this room must come to (tests and the bench)

The geometry helpers (`surface_points`, `clearance`, `ray_ranges`) are plain
2-D numpy so that tests and experiment scripts can reason about a scenario
without a physics engine; all shapes are treated as vertical prisms.
"""
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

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
    """A static obstacle: a vertical cylinder (radius, height) or a box (size = (sx, sy, sz), height = sz, yaw about z)."""
    shape: str
    x: float
    y: float
    height: float
    landmark: bool
    radius: float | None = None
    size: tuple[float, float, float] | None = None
    yaw: float = 0.0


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

    def _circles(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres (K,2) and radii (K,) of the cylinders and the poles."""
        circles = [(o.x, o.y, o.radius) for o in self.obstacles if o.shape == 'cylinder']
        circles += [(p.x, p.y, p.radius) for p in self.landmarks]
        table = np.array(circles, dtype=float).reshape(-1, 3)
        return table[:, :2], table[:, 2]

    def _boxes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centres (K,2), half extents (K,2) and yaws (K,) of the boxes."""
        boxes = [(o.x, o.y, o.size[0] / 2, o.size[1] / 2, o.yaw) for o in self.obstacles if o.shape == 'box']
        table = np.array(boxes, dtype=float).reshape(-1, 5)
        return table[:, :2], table[:, 2:4], table[:, 4]

    def surface_points(self, spacing: float = 0.01) -> np.ndarray:
        """Outline points (N,2) of every obstacle and pole, about `spacing` apart.

        This is what a laser looking from all sides would return; the planner
        experiments use it as the conservative obstacle point set.
        """
        if not (math.isfinite(spacing) and spacing > 0):
            raise ValueError(f'spacing must be a finite number > 0, got {spacing!r}')
        outlines = [np.empty((0, 2))]
        centres, radii = self._circles()
        for centre, radius in zip(centres, radii):
            count = max(8, math.ceil(2 * math.pi * radius / spacing))
            angles = np.linspace(0.0, 2 * math.pi, count, endpoint=False)
            outlines.append(centre + radius * np.column_stack([np.cos(angles), np.sin(angles)]))
        centres, halves, yaws = self._boxes()
        for centre, (hx, hy), yaw in zip(centres, halves, yaws):
            corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
            edges = []
            for begin, end in zip(corners, np.roll(corners, -1, axis=0)):
                count = max(1, math.ceil(np.linalg.norm(end - begin) / spacing))
                fractions = np.arange(count)[:, None] / count
                edges.append(begin + fractions * (end - begin))
            rotation = _rotation(yaw)
            outlines.append(centre + np.vstack(edges) @ rotation.T)
        return np.vstack(outlines)

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Distance (N,) from each (x, y) to the nearest obstacle or pole surface; negative inside one."""
        points = np.asarray(points, dtype=float)
        if points.ndim == 1:
            points = points[None, :]
        if points.ndim != 2 or points.shape[1] != 2:
            raise ValueError(f'points must have shape (N, 2), got {points.shape}')
        if not np.all(np.isfinite(points)):
            raise ValueError('points must be finite, got NaN or infinite coordinates')
        nearest = np.full(len(points), np.inf)
        centres, radii = self._circles()
        if len(radii):
            distances = np.linalg.norm(points[:, None, :] - centres[None], axis=2) - radii[None]
            nearest = np.minimum(nearest, distances.min(axis=1))
        centres, halves, yaws = self._boxes()
        for centre, half, yaw in zip(centres, halves, yaws):
            local = (points - centre) @ _rotation(yaw)
            excess = np.abs(local) - half
            outside = np.linalg.norm(np.maximum(excess, 0.0), axis=1)
            inside = np.minimum(excess.max(axis=1), 0.0)
            nearest = np.minimum(nearest, outside + inside)
        return nearest

    def ray_ranges(self, origin: tuple[float, float], angles: np.ndarray, max_range: float) -> np.ndarray:
        """Range (N,) along each ray from `origin` at map-frame `angles` to the first surface, +inf if none within max_range.

        An analytic 2-D ray cast (the simulator's laser uses pybullet); the
        experiment scripts use it to know which points a laser would return.
        """
        origin = np.asarray(origin, dtype=float)
        angles = np.asarray(angles, dtype=float)
        directions = np.column_stack([np.cos(angles), np.sin(angles)])
        hits = np.full(len(angles), np.inf)
        centres, radii = self._circles()
        for centre, radius in zip(centres, radii):
            offset = origin - centre
            half_b = directions @ offset
            discriminant = half_b ** 2 - (offset @ offset - radius ** 2)
            root = np.sqrt(np.maximum(discriminant, 0.0))
            entry = np.where(-half_b - root >= 0.0, -half_b - root, -half_b + root)
            valid = (discriminant >= 0.0) & (entry >= 0.0)
            hits = np.where(valid, np.minimum(hits, entry), hits)
        centres, halves, yaws = self._boxes()
        for centre, half, yaw in zip(centres, halves, yaws):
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
        common = {'shape', 'x', 'y', 'landmark'}
        if shape == 'cylinder':
            fields = self.mapping(value, field, common | {'radius', 'height'}, set())
            radius, size, yaw = self.number(fields['radius'], f'{field}.radius', positive=True), None, 0.0
            height = self.number(fields['height'], f'{field}.height', positive=True)
        else:
            fields = self.mapping(value, field, common | {'size'}, {'yaw'})
            raw = fields['size']
            if not isinstance(raw, list) or len(raw) != 3:
                self.fail(f'{field}.size', raw, 'a list [sx, sy, sz] of three numbers > 0')
            size = tuple(self.number(s, f'{field}.size[{i}]', positive=True) for i, s in enumerate(raw))
            radius, yaw, height = None, self.number(fields.get('yaw', 0.0), f'{field}.yaw'), size[2]
        return Obstacle(shape=shape, x=self.number(fields['x'], f'{field}.x'), y=self.number(fields['y'], f'{field}.y'),
                        height=height, landmark=self.boolean(fields['landmark'], f'{field}.landmark'),
                        radius=radius, size=size, yaw=yaw)

    def pole(self, value, field: str) -> Pole:
        fields = self.mapping(value, field, {'x', 'y', 'radius'}, {'height'})
        return Pole(x=self.number(fields['x'], f'{field}.x'), y=self.number(fields['y'], f'{field}.y'),
                    radius=self.number(fields['radius'], f'{field}.radius', positive=True),
                    height=self.number(fields.get('height', DEFAULT_POLE_HEIGHT_M), f'{field}.height', positive=True))

    def check_free(self, scenario: Scenario, obstacles: tuple[Obstacle, ...], landmarks: tuple[Pole, ...]):
        """No obstacle or pole may overlap the robot's footprint at the start or at the goal."""
        places = {'start': (scenario.start.x, scenario.start.y), 'goal': scenario.goal}
        items = [(f'obstacles[{i}]', o) for i, o in enumerate(obstacles)]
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
