"""One call for the planner node: board, learning with a self-evaluated stop (or the exact A*), path, statistics."""
import math
import time
from dataclasses import dataclass

import numpy as np

from nao_foql_planner.checkerboard import Board, build_board, course_frame, finite_array
from nao_foql_planner.config import PlannerConfig
from nao_foql_planner.exact import astar_path
from nao_foql_planner.learner import ALGORITHMS, QLearner, episodes_to_optimal, get_algorithm
from nao_foql_planner.referee import optimal_steps

EXACT = 'astar'
PLANNERS = (*ALGORITHMS, EXACT)
"""Every name a user can pick: the learners and the exact baseline (exact.py)."""


@dataclass(frozen=True, eq=False)
class PlanResult:
    """What a planning request produced.

    path_xy: (K, 2) map-frame waypoints one cell apart from the robot's cell to the target; empty on failure.
    steps_per_episode: tentative steps of each learning episode (paper Fig. 9b).
    episode_optimal: first episode after which the greedy path had the optimal number of steps and kept it
    to the last episode run (None if never; 0 for astar, which runs no episode); optimal_steps is the
    referee's optimum (None if unreachable).
    unreachable: the referee proved that no safe path exists on the board (the danger area separates the
    robot from the target, or no state of the board is safe): planning again from the same place cannot help.
    The board covers the obstacle points with margins wider than the safe distance, so a safe ring runs
    round all of them: only a target or a robot enclosed by obstacle points is cut off.
    """
    success: bool
    message: str
    path_xy: np.ndarray
    target_xy: np.ndarray
    algorithm: str
    seed: int
    episodes_run: int
    steps_per_episode: list[int]
    episode_optimal: int | None
    optimal_steps: int | None
    path_steps: int
    planning_time_ms: float
    board: Board | None
    q: np.ndarray | None
    unreachable: bool = False


def plan(obstacle_points, robot_xy, goal_xy, algorithm: str = 'foql', max_episodes: int = 200, seed: int = 0,
         config: PlannerConfig = PlannerConfig()) -> PlanResult:
    """Plan an avoidance path around the obstacle points (map frame) from robot_xy back to the course to goal_xy.

    `algorithm` is one of PLANNERS: a learner, or 'astar' (the shortest safe path, no learning). Learning
    stops when the greedy path reaches the target without entering the danger area and has stayed
    the same for config.stable_episodes consecutive episodes, or after max_episodes. The referee's optimum is
    computed only to report episode_optimal and to fail at once when no safe path exists.
    """
    began = time.perf_counter()
    robot = finite_array(robot_xy, 'robot_xy', (2,))
    goal = finite_array(goal_xy, 'goal_xy', (2,))
    points = np.asarray(obstacle_points, dtype=float)
    points = points.reshape(0, 2) if points.size == 0 else finite_array(points, 'obstacle_points', (None, 2))
    if isinstance(algorithm, str) and algorithm not in PLANNERS:
        raise ValueError(f'algorithm must be one of {", ".join(PLANNERS)}, got {algorithm!r}')
    name = EXACT if algorithm == EXACT else get_algorithm(algorithm).name
    if isinstance(max_episodes, bool) or not isinstance(max_episodes, int) or max_episodes < 1:
        raise ValueError(f'max_episodes must be an integer >= 1, got {max_episodes!r}')
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f'seed must be an integer >= 0, got {seed!r}')
    if not isinstance(config, PlannerConfig):
        raise ValueError(f'config must be a PlannerConfig, got {config!r}')

    def result(success, message, path_xy, target_xy, board=None, learner=None, steps=(), path_steps=0,
               episode_optimal=None, optimum=None, unreachable=False):
        return PlanResult(success=success, message=message, path_xy=path_xy, target_xy=target_xy, algorithm=name,
                          seed=int(seed), episodes_run=len(steps), steps_per_episode=list(steps),
                          episode_optimal=episode_optimal, optimal_steps=optimum, path_steps=path_steps,
                          planning_time_ms=(time.perf_counter() - began) * 1e3, board=board,
                          q=None if learner is None else learner.q, unreachable=unreachable)

    if np.hypot(*(goal - robot)) < config.cell_size_m / 2:
        return result(True, 'the robot is already at the goal', robot[None], robot)
    if len(points) == 0:
        path = _straight_path(robot, goal, config.cell_size_m)
        return result(True, 'no obstacle points: straight path to the goal', path, path[-1],
                      path_steps=len(path) - 1, optimum=len(path) - 1)

    board = build_board(points, robot, goal, config)
    notes = list(board.warnings)
    target_xy = board.state_xy([board.target])[0]
    if board.danger[board.start] or board.danger[board.target]:
        return result(False, '; '.join(notes), np.empty((0, 2)), target_xy, board=board, unreachable=True)
    if board.start == board.target:
        return result(True, '; '.join(notes + ['the robot is already at the target cell']),
                      board.state_xy([board.start]), target_xy, board=board, optimum=0)
    if name == EXACT:
        exact = astar_path(board)  # the baseline's path is its own optimum: no second search by the referee
        optimum = None if exact is None else len(exact) - 1
    else:
        optimum = optimal_steps(board)
    if optimum is None:
        notes.append(f'no safe path to the target: the danger area (within {config.safe_distance_m} m of an '
                     'obstacle point) separates the robot from it')
        return result(False, '; '.join(notes), np.empty((0, 2)), target_xy, board=board, unreachable=True)

    if name == EXACT:
        return result(True, '; '.join(notes), board.state_xy(exact), target_xy, board=board, path_steps=optimum,
                      episode_optimal=0, optimum=optimum)
    learner = QLearner(board, name, seed)
    steps, path_steps, path, repeats = [], [], None, 0
    while learner.episodes_run < max_episodes and repeats < config.stable_episodes:
        steps.append(learner.run_episode())
        previous, path = path, learner.greedy_path()
        repeats = (repeats + 1 if previous is not None and path.states == previous.states else 1) if path.reached else 0
        path_steps.append(path.steps if path.reached else -1)
    episode_optimal = episodes_to_optimal(np.array([path_steps]), optimum)[0]
    if not path.reached:
        notes.append(f'no safe greedy path after {learner.episodes_run} episodes (its last try ended in a '
                     f'{path.outcome}); raise max_episodes or try another algorithm')
        return result(False, '; '.join(notes), np.empty((0, 2)), target_xy, board=board, learner=learner,
                      steps=steps, optimum=optimum)
    if repeats < config.stable_episodes:
        notes.append(f'stopped at max_episodes={max_episodes} before the path was stable for '
                     f'{config.stable_episodes} episodes')
    return result(True, '; '.join(notes), board.state_xy(list(path.states)), target_xy, board=board,
                  learner=learner, steps=steps, path_steps=path.steps, episode_optimal=episode_optimal,
                  optimum=optimum)


def _straight_path(robot: np.ndarray, goal: np.ndarray, cell: float) -> np.ndarray:
    """Waypoints one cell apart from the robot along the course to the goal's nearest cell."""
    heading = course_frame(robot, goal)
    cells = math.floor(np.hypot(*(goal - robot)) / cell + 0.5)
    return robot + np.arange(cells + 1)[:, None] * cell * np.array([math.cos(heading), math.sin(heading)])
