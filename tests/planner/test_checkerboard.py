"""The checkerboard model: geometry, danger area, Eq. 6 rewards, episode options as transition tables."""
import math

import numpy as np
import pytest

from nao_foql_planner.checkerboard import ACTIONS, board_from_grid, build_board
from nao_foql_planner.config import PlannerConfig

FORWARD, BACKWARD, LEFT, RIGHT = range(4)


def test_paper_board_geometry(paper_board):
    assert ACTIONS == ('forward', 'backward', 'left', 'right')
    assert paper_board.size_m == pytest.approx((1.2, 1.5))
    assert paper_board.state_xy([paper_board.start])[0] == pytest.approx([0.2, 0.0])
    assert paper_board.state_xy([paper_board.target])[0] == pytest.approx([1.5, 0.0])
    assert paper_board.warnings == ()


def test_board_covers_the_points_with_the_margins(paper_board):
    coords = paper_board.board_coords()
    points = paper_board.to_board(paper_board.obstacle_points)
    half_cell = paper_board.cell_size / 2 + 1e-9
    for axis in range(2):
        low_margin = points[:, axis].min() - coords[:, axis].min()
        high_margin = coords[:, axis].max() - points[:, axis].max()
        for margin in (low_margin, high_margin):
            assert 0.4 - half_cell <= margin <= 0.4 + half_cell


def test_danger_area_is_within_the_safe_distance(paper_board):
    states = paper_board.state_xy()
    distances = np.linalg.norm(states[:, None] - paper_board.obstacle_points[None], axis=2).min(axis=1)
    assert np.array_equal(paper_board.danger, distances <= 0.3 + 1e-9)
    assert np.allclose(paper_board.clearance, distances)


def test_rewards_follow_eq_6(paper_board):
    rewards = paper_board.state_rewards()
    assert rewards[paper_board.target] == 100.0
    assert np.all(rewards[paper_board.danger] == -100.0)
    safe = ~paper_board.danger
    safe[paper_board.target] = False
    assert np.all(rewards[safe] == 0.0)


def test_the_board_follows_the_course_in_any_direction(paper_problem):
    points, robot, goal = paper_problem
    reference = build_board(points, robot, goal)
    for heading in (math.pi / 2, 2.5, -2.0):
        rotation = np.array([[math.cos(heading), -math.sin(heading)], [math.sin(heading), math.cos(heading)]])
        turned = build_board((points - robot) @ rotation.T + robot, robot, (goal - robot) @ rotation.T + robot)
        assert turned.shape == reference.shape
        assert np.array_equal(turned.danger, reference.danger)
        assert (turned.start, turned.target) == (reference.start, reference.target)
        assert np.allclose(turned.state_xy(), (reference.state_xy() - robot) @ rotation.T + robot)


def grid(collision='terminate', off_board='mask'):
    """3 x 3 states, danger at (1, 1), start (0, 1), target (2, 1)."""
    danger = np.zeros((3, 3), dtype=bool)
    danger[1, 1] = True
    return board_from_grid(danger, (0, 1), (2, 1), PlannerConfig(collision=collision, off_board=off_board))


def test_transitions_with_terminal_collisions_and_masked_edges():
    board = grid()
    start = board.start
    assert board.collides[start, FORWARD] and board.terminal[start, FORWARD]
    assert board.reward[start, FORWARD] == -100.0
    assert not board.valid[start, BACKWARD]
    assert board.next_state[start, LEFT] == start + 1 and board.reward[start, LEFT] == 0.0
    assert not board.terminal[start, LEFT]
    beside_target = 1 * 3 + 0
    assert board.reaches[beside_target, FORWARD] is np.False_
    corner = 2 * 3 + 0
    assert board.reaches[corner, LEFT] and board.terminal[corner, LEFT] and board.reward[corner, LEFT] == 100.0


def test_bounce_keeps_the_robot_in_place():
    board = grid(collision='bounce')
    start = board.start
    assert board.collides[start, FORWARD] and not board.terminal[start, FORWARD]
    assert board.next_state[start, FORWARD] == start and board.reward[start, FORWARD] == -100.0


def test_off_board_moves_can_count_as_danger():
    board = grid(off_board='danger')
    start = board.start
    assert board.valid[start, BACKWARD] and board.collides[start, BACKWARD]
    assert board.reward[start, BACKWARD] == -100.0 and board.terminal[start, BACKWARD]
    assert board.valid.all()


def test_start_and_target_in_the_danger_area_are_moved_with_a_warning():
    board = build_board([[0.1, 0.0]], [0.0, 0.0], [2.0, 0.0])
    assert not board.danger[board.start]
    assert any('start' in warning for warning in board.warnings)
    assert np.linalg.norm(board.state_xy([board.start])[0] - [0.1, 0.0]) > 0.3
    board = build_board([[1.0, 0.0], [1.0, 0.1]], [0.0, 0.0], [1.0, 0.0])
    assert not board.danger[board.target]
    assert any('target' in warning for warning in board.warnings)


def test_target_is_the_goal_when_the_goal_comes_first():
    board = build_board([[0.5, 0.4], [1.5, 0.4]], [0.0, 0.0], [0.8, 0.0])
    assert board.state_xy([board.target])[0] == pytest.approx([0.8, 0.0])


def test_target_is_first_safe_course_cell_beyond_the_points():
    board = build_board([[0.5, 0.0]], [0.0, 0.0], [3.0, 0.0])
    assert board.state_xy([board.target])[0] == pytest.approx([0.9, 0.0])


@pytest.mark.parametrize('points, robot, goal, name', [
    ([[np.nan, 0.0]], [0, 0], [1, 0], 'obstacle_points'),
    ([[0.5, 0.0, 0.0]], [0, 0], [1, 0], 'obstacle_points'),
    (np.empty((0, 2)), [0, 0], [1, 0], 'obstacle_points'),
    ([[0.5, 0.0]], [np.inf, 0], [1, 0], 'robot_xy'),
    ([[0.5, 0.0]], [0, 0, 0], [1, 0], 'robot_xy'),
    ([[0.5, 0.0]], [0, 0], [0, 0], 'goal_xy'),
])
def test_bad_input_names_the_argument(points, robot, goal, name):
    with pytest.raises(ValueError, match=name):
        build_board(points, robot, goal)


@pytest.mark.parametrize('field, value', [
    ('safe_distance_m', -0.3), ('cell_size_m', 0.0), ('margin_m', float('nan')), ('gamma', 1.0), ('k', 1.0),
    ('collision', 'explode'), ('off_board', 'wrap'), ('max_steps_per_episode', 0), ('stable_episodes', 2.5),
    ('danger_reward', 10.0), ('fis_danger_reading', 'both'),
])
def test_config_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        PlannerConfig(**{field: value})


def test_grid_board_rejects_bad_cells():
    danger = np.zeros((3, 3), dtype=bool)
    danger[1, 1] = True
    with pytest.raises(ValueError, match='start_cell'):
        board_from_grid(danger, (1, 1), (2, 1))
    with pytest.raises(ValueError, match='target_cell'):
        board_from_grid(danger, (0, 0), (3, 1))


def test_a_state_exactly_at_the_safe_distance_is_in_the_danger_area():
    """Eq. 6's danger area is closed: clearance <= safe distance (with the stated rounding tolerance)."""
    from nao_foql_planner.checkerboard import ROUNDING_TOLERANCE_M
    limit = 0.3 + ROUNDING_TOLERANCE_M
    for offset, in_danger in ((limit, True), (math.nextafter(limit, 1.0), False)):
        board = build_board([[offset, 0.0]], [0.0, 0.0], [5.0, 0.0], PlannerConfig())
        robot_state = -board.first_cell[0] * board.shape[1] - board.first_cell[1]
        assert board.clearance[robot_state] == offset
        assert bool(board.danger[robot_state]) is in_danger
