"""Generated avoidance problems: seeded rooms nobody drew, for measuring learners beyond the paper's board.

`random_problem(seed)` returns (obstacle points, robot_xy, goal_xy) in a frame
whose x axis runs from the robot, at the origin, to the goal:

- course: the goal lies 2.5 to 4.0 m ahead on the x axis;
- obstacles: 1 to 5 of them, each a disc (radius 0.05 to 0.30 m), a box
  (sides 0.1 to 0.6 m, any yaw), a wall (0.05 m thick, 0.4 to 1.2 m long, any
  yaw) or an L (two such walls at a right angle), their centres uniformly in
  0.8 m .. (goal - 0.8 m) along the course and within 0.6 m of it across;
- points: the whole outline of each obstacle, one point per 0.02 m (what the
  planner would get from a laser that saw every side).

A draw is kept only if its board is a real avoidance problem: the course
meets the danger area (an obstacle within the safe distance of the straight
line), neither the robot nor the goal lies in the danger area, and a safe path
exists on the board. Otherwise the next draw of the same generator is taken,
so a seed always gives the same problem.
"""
import math

import numpy as np
from scipy.spatial import cKDTree

from nao_foql_planner.checkerboard import build_board
from nao_foql_planner.config import PlannerConfig
from nao_foql_planner.referee import optimal_steps

SHAPES = ('disc', 'box', 'wall', 'l_shape')
OUTLINE_SPACING_M = 0.02
COURSE_M = (2.5, 4.0)
OBSTACLES = (1, 5)
END_CLEARANCE_M = 0.8
ACROSS_M = 0.6
MAX_DRAWS = 1000


def _segment(start, end, spacing=OUTLINE_SPACING_M):
    count = max(int(math.ceil(np.hypot(*(end - start)) / spacing)), 1)
    return start + np.linspace(0.0, 1.0, count + 1)[:, None] * (end - start)


def _rectangle(centre, length, width, yaw):
    """Outline points of a length x width rectangle turned by yaw about its centre."""
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]) * [length / 2, width / 2]
    rotation = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    corners = corners @ rotation.T + centre
    return np.vstack([_segment(corners[k], corners[k + 1]) for k in range(4)])


def obstacle_outline(rng: np.random.Generator, centre: np.ndarray) -> tuple[str, np.ndarray]:
    """One obstacle of a random shape and size at `centre`: (shape, outline points)."""
    shape = SHAPES[rng.integers(len(SHAPES))]
    yaw = rng.uniform(0.0, math.pi)
    if shape == 'disc':
        radius = rng.uniform(0.05, 0.30)
        angles = np.linspace(0.0, 2 * math.pi, math.ceil(2 * math.pi * radius / OUTLINE_SPACING_M), endpoint=False)
        return shape, centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])
    if shape == 'box':
        return shape, _rectangle(centre, rng.uniform(0.1, 0.6), rng.uniform(0.1, 0.6), yaw)
    length = rng.uniform(0.4, 1.2)
    wall = _rectangle(centre, length, 0.05, yaw)
    if shape == 'wall':
        return shape, wall
    arm = rng.uniform(0.4, 1.2)
    corner = centre + length / 2 * np.array([math.cos(yaw), math.sin(yaw)])
    arm_yaw = yaw + math.pi / 2
    arm_centre = corner + arm / 2 * np.array([math.cos(arm_yaw), math.sin(arm_yaw)])
    return shape, np.vstack([wall, _rectangle(arm_centre, arm, 0.05, arm_yaw)])


def draw_problem(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
    """One draw, kept or not: (points, robot_xy, goal_xy, shapes)."""
    goal = np.array([rng.uniform(*COURSE_M), 0.0])
    outlines, shapes = [], []
    for _ in range(rng.integers(OBSTACLES[0], OBSTACLES[1] + 1)):
        centre = np.array([rng.uniform(END_CLEARANCE_M, goal[0] - END_CLEARANCE_M), rng.uniform(-ACROSS_M, ACROSS_M)])
        shape, outline = obstacle_outline(rng, centre)
        outlines.append(outline)
        shapes.append(shape)
    return np.vstack(outlines), np.zeros(2), goal, tuple(shapes)


def is_avoidance_problem(points, robot, goal, config: PlannerConfig = PlannerConfig()) -> bool:
    """The course meets the danger area, robot and goal are safe, and the board has a safe path."""
    safe = config.safe_distance_m
    tree = cKDTree(points)
    course = _segment(robot, goal, config.cell_size_m / 2)
    if tree.query(course)[0].min() > safe:
        return False
    if tree.query(robot)[0] <= safe + config.cell_size_m or tree.query(goal)[0] <= safe + config.cell_size_m:
        return False
    board = build_board(points, robot, goal, config)
    return not board.warnings and optimal_steps(board) is not None


def random_problem(seed: int, config: PlannerConfig = PlannerConfig()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The seed's avoidance problem: (obstacle points (N, 2), robot_xy, goal_xy) (module docstring)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f'seed must be an integer >= 0, got {seed!r}')
    rng = np.random.default_rng([int(seed), 0xB0A2D])
    for _ in range(MAX_DRAWS):
        points, robot, goal, _shapes = draw_problem(rng)
        if is_avoidance_problem(points, robot, goal, config):
            return points, robot, goal
    raise RuntimeError(f'no avoidance problem in {MAX_DRAWS} draws of seed {seed}')
