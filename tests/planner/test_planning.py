"""plan(): the one call of the planner node; properties over random layouts; bad input."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nao_foql_planner.config import PlannerConfig
from nao_foql_planner.planning import plan


def test_paper_plan_is_a_safe_optimal_path(paper_problem):
    points, robot, goal = paper_problem
    result = plan(points, robot, goal, 'foql', max_episodes=200, seed=0)
    assert result.success, result.message
    assert result.path_xy[0] == pytest.approx(robot)
    assert result.path_xy[-1] == pytest.approx([1.5, 0.0])
    assert result.target_xy == pytest.approx([1.5, 0.0])
    assert result.optimal_steps == 21 and result.path_steps == 21
    assert result.episodes_run == len(result.steps_per_episode) <= 200
    assert result.episode_optimal is not None and result.episode_optimal <= result.episodes_run
    assert result.planning_time_ms > 0 and result.board is not None and result.q.shape == (result.board.n_states, 4)


def test_learning_stops_once_the_path_is_stable(paper_problem):
    points, robot, goal = paper_problem
    config = PlannerConfig(stable_episodes=3)
    result = plan(points, robot, goal, 'foql', max_episodes=500, seed=1, config=config)
    assert result.success and result.episodes_run < 500
    again = plan(points, robot, goal, 'foql', max_episodes=500, seed=1, config=PlannerConfig(stable_episodes=10))
    assert again.episodes_run >= result.episodes_run + 7


def test_the_same_seed_gives_the_same_plan(paper_problem):
    first = plan(*paper_problem, 'foql', 200, 7)
    second = plan(*paper_problem, 'foql', 200, 7)
    assert np.array_equal(first.path_xy, second.path_xy) and first.steps_per_episode == second.steps_per_episode


def test_no_obstacles_gives_a_straight_path():
    result = plan(np.empty((0, 2)), [1.0, 1.0], [1.0, 1.52], 'foql', 100, 0)
    assert result.success and result.episodes_run == 0
    assert result.path_xy == pytest.approx(np.array([[1.0, 1.0 + 0.1 * i] for i in range(6)]))
    assert plan([], [0, 0], [0.02, 0], 'foql', 100, 0).path_xy == pytest.approx(np.zeros((1, 2)))


def test_an_unreachable_target_is_an_explicit_failure():
    ring = [[0.7 * math.cos(a), 0.7 * math.sin(a)] for a in np.linspace(0, 2 * math.pi, 60, endpoint=False)]
    result = plan(ring, [0.0, 0.0], [2.0, 0.0], 'foql', 100, 0)
    assert not result.success and 'no safe path' in result.message
    assert result.path_xy.shape == (0, 2) and result.episodes_run == 0


def test_a_learner_that_does_not_find_the_way_fails_explicitly(paper_problem):
    result = plan(*paper_problem, 'traditional', max_episodes=20, seed=0)
    assert not result.success and 'no safe greedy path after 20 episodes' in result.message
    assert result.path_xy.shape == (0, 2) and result.episodes_run == 20


def test_start_in_the_danger_area_is_moved_with_a_warning():
    result = plan([[0.15, 0.05]], [0.0, 0.0], [1.5, 0.0], 'foql', 300, 0)
    assert result.success and 'start' in result.message
    assert np.linalg.norm(result.path_xy[0] - [0.15, 0.05]) > 0.3


@pytest.mark.parametrize('kwargs, name', [
    ({'obstacle_points': [[np.nan, 1.0]]}, 'obstacle_points'),
    ({'robot_xy': [0.0, np.inf]}, 'robot_xy'),
    ({'goal_xy': [1.0]}, 'goal_xy'),
    ({'algorithm': 'dqn'}, 'algorithm'),
    ({'max_episodes': 0}, 'max_episodes'),
    ({'seed': -2}, 'seed'),
    ({'config': {'gamma': 0.9}}, 'config'),
])
def test_bad_input_names_the_argument(kwargs, name):
    arguments = {'obstacle_points': [[1.0, 0.0]], 'robot_xy': [0.0, 0.0], 'goal_xy': [2.0, 0.0]} | kwargs
    with pytest.raises(ValueError, match=name):
        plan(**arguments)


coordinate = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(obstacles=st.lists(st.tuples(st.floats(0.4, 1.6), coordinate), min_size=1, max_size=4),
       heading=st.floats(-math.pi, math.pi), algorithm=st.sampled_from(['foql', 'optimized']))
def test_any_returned_path_is_safe_connected_and_ends_at_the_target(obstacles, heading, algorithm):
    rotation = np.array([[math.cos(heading), -math.sin(heading)], [math.sin(heading), math.cos(heading)]])
    robot = np.array([0.3, -0.2])
    points = np.array(obstacles) @ rotation.T + robot
    goal = np.array([2.2, 0.0]) @ rotation.T + robot
    result = plan(points, robot, goal, algorithm, max_episodes=150, seed=0)
    board = result.board
    assert result.episodes_run <= 150
    assert all(1 <= steps <= board.config.max_steps_per_episode for steps in result.steps_per_episode)
    if not result.success:
        assert result.message and result.path_xy.shape == (0, 2)
        return
    path = result.path_xy
    clearance = np.linalg.norm(path[:, None] - points[None], axis=2).min(axis=1)
    assert np.all(clearance > board.config.safe_distance_m)
    assert np.allclose(np.linalg.norm(np.diff(path, axis=0), axis=1), board.cell_size)
    along = board.to_board(path)
    assert np.allclose(along, np.round(along / board.cell_size) * board.cell_size, atol=1e-9)
    assert path[-1] == pytest.approx(result.target_xy)
    if 'start' not in result.message:
        assert path[0] == pytest.approx(robot)
    assert result.path_steps == len(path) - 1 >= result.optimal_steps
