"""The exact baseline astar against the breadth-first referee, on the paper's board and generated ones."""
import numpy as np
import pytest

from nao_foql_planner.boards import random_problem
from nao_foql_planner.checkerboard import board_from_grid, build_board
from nao_foql_planner.exact import astar_path
from nao_foql_planner.planning import plan
from nao_foql_planner.referee import optimal_steps


def assert_safe_connected_path(board, states):
    assert states[0] == board.start and states[-1] == board.target
    assert not board.danger[states].any()
    i, j = np.divmod(np.array(states), board.shape[1])
    assert np.all(np.abs(np.diff(i)) + np.abs(np.diff(j)) == 1)  # one cell per move


@pytest.mark.parametrize('seed', range(30))
def test_astar_is_as_short_as_the_referees_path_and_safe(seed):
    board = build_board(*random_problem(seed))
    states = astar_path(board)
    assert len(states) - 1 == optimal_steps(board)
    assert_safe_connected_path(board, states)


def test_astar_on_the_paper_board_and_through_plan(paper_problem, paper_board):
    assert len(astar_path(paper_board)) - 1 == optimal_steps(paper_board) == 21
    result = plan(*paper_problem, 'astar')
    assert result.success and result.algorithm == 'astar' and result.path_steps == 21
    assert result.episodes_run == 0 and result.episode_optimal == 0 and result.optimal_steps == 21
    np.testing.assert_allclose(result.path_xy, paper_board.state_xy(astar_path(paper_board)))


def test_astar_when_no_safe_path_exists_and_when_start_is_the_target():
    wall = np.zeros((5, 5), dtype=bool)
    wall[2, :] = True
    assert astar_path(board_from_grid(wall, (0, 2), (4, 2))) is None
    assert astar_path(board_from_grid(wall, (0, 2), (0, 2))) == [2]


def test_astar_takes_the_detour_a_straight_heuristic_hides():
    """A U-shaped pocket faces the start: the Manhattan heuristic leads into it, the path goes round it."""
    danger = np.zeros((9, 9), dtype=bool)
    danger[5, 2:7] = danger[2:6, 2] = danger[2:6, 6] = True  # open towards the start (i = 0)
    board = board_from_grid(danger, (0, 4), (8, 4))
    states = astar_path(board)
    assert len(states) - 1 == optimal_steps(board)
    assert_safe_connected_path(board, states)
    with pytest.raises(ValueError, match='one of'):
        plan(np.ones((1, 2)), (0.0, 0.0), (2.0, 0.0), 'dijkstra')


def test_plan_with_astar_says_unreachable_when_the_robot_is_walled_in():
    angles = np.linspace(0.0, 2 * np.pi, 400, endpoint=False)
    ring = 0.6 * np.column_stack([np.cos(angles), np.sin(angles)])  # its danger area encloses the robot's cell
    result = plan(ring, (0.0, 0.0), (2.0, 0.0), 'astar')
    learned = plan(ring, (0.0, 0.0), (2.0, 0.0), 'foql')
    assert not result.success and result.unreachable and result.optimal_steps is None
    assert result.message == learned.message and learned.unreachable
