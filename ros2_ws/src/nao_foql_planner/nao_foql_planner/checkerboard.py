"""The checkerboard path-planning model (paper section 3.3).

A grid of square cells (0.1 m) whose intersections are the states, laid along
the robot's straight course: the longitudinal axis points from the robot to
the goal, the transverse axis to its left, and the robot's own position is a
state, so a path starts exactly where the robot stands, for any goal direction.

The board covers the obstacle points with the margins (0.4 m): its size is
(h_max + 2 margin) x (l_max + 2 margin), h_max and l_max being the transverse
and longitudinal extents of the points, each edge rounded to the nearest grid
line (so a margin is between margin - cell/2 and margin + cell/2). It is
extended if needed to hold the robot's cell and the target cell.

The target (the paper's blue point) is where the robot rejoins its straight
course beyond the obstacles: the first safe state on the course line past the
farthest obstacle point, or the goal's cell if the goal comes first.

States within (<=) the safe distance (0.3 m) of an obstacle point form the
danger area. The rewards of entering a state are those of Eq. 6. What a move does is
precomputed per (state, action) in the transition tables, which encode the
episode options of PlannerConfig (collision, off_board), so that the learner
is one piece of code for every reading of the paper.
"""
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from nao_foql_planner.config import PlannerConfig

ACTIONS = ('forward', 'backward', 'left', 'right')
"""Action order; greedy ties go to the earliest action in it."""

ACTION_CELLS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]])
"""(longitudinal, transverse) cells per action: u_forward = [0.1, 0, 0], u_backward = [-0.1, 0, 0], ..."""

ROUNDING_TOLERANCE_M = 1e-9
"""A state exactly at the safe distance is in the danger area whatever the floating-point rounding."""


def finite_array(value, name: str, shape: tuple) -> np.ndarray:
    """`value` as a float array of the given shape (None = any length), else ValueError naming `name`."""
    array = np.asarray(value, dtype=float)
    if array.ndim != len(shape) or any(want is not None and have != want for have, want in zip(array.shape, shape)):
        expected = '(' + ', '.join('N' if want is None else str(want) for want in shape) + ')'
        raise ValueError(f'{name} must have shape {expected}, got shape {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{name} must hold finite coordinates, got NaN or infinite values in {array.tolist()!r:.200}')
    return array


def _round_half_up(value: float) -> int:
    return math.floor(value + 0.5)


@dataclass(frozen=True, eq=False)
class Board:
    """The checkerboard: geometry, danger area, start, target and the transition tables (n_states, 4).

    State index = i * shape[1] + j, with i the longitudinal and j the transverse grid index;
    cell (i, j) lies at board coordinates ((first_cell[0] + i) * cell_size, (first_cell[1] + j) * cell_size)
    relative to the robot's cell.
    """
    origin_xy: np.ndarray
    heading: float
    cell_size: float
    first_cell: tuple[int, int]
    shape: tuple[int, int]
    obstacle_points: np.ndarray
    clearance: np.ndarray
    danger: np.ndarray
    start: int
    target: int
    next_state: np.ndarray
    reward: np.ndarray
    terminal: np.ndarray
    valid: np.ndarray
    collides: np.ndarray
    reaches: np.ndarray
    warnings: tuple[str, ...]
    config: PlannerConfig

    @property
    def n_states(self) -> int:
        return self.shape[0] * self.shape[1]

    @property
    def size_m(self) -> tuple[float, float]:
        """(transverse, longitudinal) extent of the board in metres, as the paper writes it (1.2 m x 1.5 m)."""
        return ((self.shape[1] - 1) * self.cell_size, (self.shape[0] - 1) * self.cell_size)

    def board_coords(self, states=None) -> np.ndarray:
        """(K, 2) longitudinal and transverse coordinates [m] of the states (all if None) relative to the robot's cell."""
        states = np.arange(self.n_states) if states is None else np.asarray(states)
        i, j = np.divmod(states, self.shape[1])
        return np.column_stack([self.first_cell[0] + i, self.first_cell[1] + j]) * self.cell_size

    def state_xy(self, states=None) -> np.ndarray:
        """(K, 2) map-frame positions of the states (all if None)."""
        return self.to_map(self.board_coords(states))

    def to_map(self, board_coords: np.ndarray) -> np.ndarray:
        cos, sin = math.cos(self.heading), math.sin(self.heading)
        coords = np.asarray(board_coords, dtype=float)
        return self.origin_xy + coords[:, :1] * np.array([cos, sin]) + coords[:, 1:] * np.array([-sin, cos])

    def to_board(self, xy: np.ndarray) -> np.ndarray:
        cos, sin = math.cos(self.heading), math.sin(self.heading)
        offset = np.asarray(xy, dtype=float).reshape(-1, 2) - self.origin_xy
        return np.column_stack([offset @ np.array([cos, sin]), offset @ np.array([-sin, cos])])

    def state_rewards(self) -> np.ndarray:
        """Eq. 6 per state: the reward of entering it (+100 target, -100 danger area, 0 safe area)."""
        reward = np.where(self.danger, self.config.danger_reward, 0.0)
        reward[self.target] = self.config.target_reward
        return reward


def course_frame(robot_xy: np.ndarray, goal_xy: np.ndarray) -> float:
    """Heading of the straight course robot -> goal, the board's longitudinal axis."""
    delta = goal_xy - robot_xy
    if np.hypot(*delta) == 0.0:
        raise ValueError(f'goal_xy must differ from robot_xy, both are {robot_xy.tolist()}')
    return math.atan2(delta[1], delta[0])


def build_board(obstacle_points, robot_xy, goal_xy, config: PlannerConfig = PlannerConfig()) -> Board:
    """Lay the checkerboard over the obstacle points (map frame) for a robot at robot_xy heading to goal_xy."""
    points = finite_array(obstacle_points, 'obstacle_points', (None, 2))
    robot = finite_array(robot_xy, 'robot_xy', (2,))
    goal = finite_array(goal_xy, 'goal_xy', (2,))
    if len(points) == 0:
        raise ValueError('obstacle_points is empty: a board needs at least one obstacle point')
    heading = course_frame(robot, goal)
    cell, safe = config.cell_size_m, config.safe_distance_m
    cos, sin = math.cos(heading), math.sin(heading)
    offsets = points - robot
    along, across = offsets @ np.array([cos, sin]), offsets @ np.array([-sin, cos])
    tree = cKDTree(np.column_stack([along, across]))

    target_i = _target_index(tree, float(along.max()), float(np.hypot(*(goal - robot))), cell, safe)
    first = (min(_round_half_up((along.min() - config.margin_m) / cell), 0),
             min(_round_half_up((across.min() - config.margin_m) / cell), 0))
    last = (max(_round_half_up((along.max() + config.margin_m) / cell), target_i),
            max(_round_half_up((across.max() + config.margin_m) / cell), 0))
    shape = (last[0] - first[0] + 1, last[1] - first[1] + 1)
    i, j = np.divmod(np.arange(shape[0] * shape[1]), shape[1])
    coords = np.column_stack([first[0] + i, first[1] + j]) * cell
    clearance, _ = tree.query(coords)
    danger = clearance <= safe + ROUNDING_TOLERANCE_M

    warnings = []
    start = _nearest_safe(coords, danger, (-first[0]) * shape[1] - first[1], 'start (the robot)', warnings)
    target = _nearest_safe(coords, danger, (target_i - first[0]) * shape[1] - first[1], 'target', warnings)
    return Board(origin_xy=robot, heading=heading, cell_size=cell, first_cell=first, shape=shape,
                 obstacle_points=points, clearance=clearance, danger=danger, start=start, target=target,
                 warnings=tuple(warnings), config=config, **_transitions(shape, danger, target, config))


def board_from_grid(danger, start_cell: tuple[int, int], target_cell: tuple[int, int],
                    config: PlannerConfig = PlannerConfig()) -> Board:
    """A hand-made board: danger (n_long, n_trans) bool, start and target as (i, j) grid indices.

    For experiments and tests on layouts that no set of obstacle points gives exactly. The map frame is
    the board frame with the first cell at the origin; the FIS's obstacle distance D of a state is its
    distance to the nearest danger state (infinite if there is none).
    """
    danger = np.asarray(danger, dtype=bool)
    if danger.ndim != 2 or danger.size < 2:
        raise ValueError(f'danger must be a 2-D grid of at least 2 states, got shape {danger.shape}')
    shape = danger.shape
    cells = {}
    for name, cell in (('start_cell', start_cell), ('target_cell', target_cell)):
        i, j = cell
        if not (0 <= i < shape[0] and 0 <= j < shape[1]):
            raise ValueError(f'{name} must be a grid index inside {shape}, got {cell!r}')
        if danger[i, j]:
            raise ValueError(f'{name} {cell!r} lies in the danger area')
        cells[name] = i * shape[1] + j
    i, j = np.divmod(np.arange(danger.size), shape[1])
    coords = np.column_stack([i, j]) * config.cell_size_m
    flat = danger.reshape(-1)
    clearance = (cKDTree(coords[flat]).query(coords)[0] if flat.any() else np.full(danger.size, np.inf))
    return Board(origin_xy=np.zeros(2), heading=0.0, cell_size=config.cell_size_m, first_cell=(0, 0), shape=shape,
                 obstacle_points=np.empty((0, 2)), clearance=clearance, danger=flat, start=cells['start_cell'],
                 target=cells['target_cell'], warnings=(), config=config,
                 **_transitions(shape, flat, cells['target_cell'], config))


def _target_index(tree: cKDTree, farthest_along: float, goal_distance: float, cell: float, safe: float) -> int:
    """Longitudinal cell index of the target: the goal's cell, or the first safe course cell past the obstacles if that comes first."""
    goal_i = _round_half_up(goal_distance / cell)
    candidate = max(math.floor(farthest_along / cell) + 1, 1)
    while candidate < goal_i and tree.query([candidate * cell, 0.0])[0] <= safe + ROUNDING_TOLERANCE_M:
        candidate += 1
    return min(candidate, goal_i)


def _nearest_safe(coords: np.ndarray, danger: np.ndarray, state: int, what: str, warnings: list) -> int:
    """`state`, or the nearest safe state (a warning is added) if it lies in the danger area; ties go to the lowest index."""
    if not danger[state]:
        return state
    safe_states = np.flatnonzero(~danger)
    if len(safe_states) == 0:
        warnings.append(f'the {what} is in the danger area and no state of the board is safe')
        return state
    distances = np.linalg.norm(coords[safe_states] - coords[state], axis=1)
    moved = int(safe_states[np.argmin(distances)])
    warnings.append(f'the {what} was in the danger area; moved {distances.min():.2f} m to the nearest safe cell')
    return moved


def _transitions(shape: tuple[int, int], danger: np.ndarray, target: int, config: PlannerConfig) -> dict:
    """The (n_states, 4) tables of what each move does under the episode options."""
    n_states = shape[0] * shape[1]
    i, j = np.divmod(np.arange(n_states), shape[1])
    ni, nj = i[:, None] + ACTION_CELLS[:, 0], j[:, None] + ACTION_CELLS[:, 1]
    inside = (ni >= 0) & (ni < shape[0]) & (nj >= 0) & (nj < shape[1])
    neighbour = np.where(inside, ni * shape[1] + nj, 0)
    off_board_is_danger = config.off_board == 'danger'
    collides = np.where(inside, danger[neighbour], off_board_is_danger)
    reaches = inside & (neighbour == target) & ~collides
    stays = np.broadcast_to(np.arange(n_states)[:, None], (n_states, 4))
    return {
        'valid': inside | off_board_is_danger,
        'collides': collides,
        'reaches': reaches,
        'reward': np.where(reaches, config.target_reward, np.where(collides, config.danger_reward, 0.0)),
        'terminal': reaches | (collides & (config.collision == 'terminate')),
        'next_state': np.where(collides | ~inside, stays, neighbour),
    }
