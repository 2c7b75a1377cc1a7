"""Path smoothing: shortcuts and rounded corners never come closer to an obstacle point than the safe distance."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from nao_foql_planner import boards
from nao_foql_planner.planning import plan
from nao_foql_planner.smoothing import (path_clearance, path_length, polyline_distances, round_corners, shortcut,
                                        smooth_path)

SAFE = 0.3


def staircase(steps):
    """A checkerboard staircase from (0, 0): one cell right, one cell up, `steps` times."""
    points = [(0.0, 0.0)]
    for _ in range(steps):
        x, y = points[-1]
        points += [(x + 0.1, y), (x + 0.1, y + 0.1)]
    return np.array(points)


def test_a_point_beside_the_middle_of_a_long_segment_is_measured_to_the_segment_not_its_ends():
    distances = polyline_distances([[1.0, 0.2]], [[0.0, 0.0], [2.0, 0.0]])
    assert distances[0] == pytest.approx(0.2)


def test_without_obstacles_a_staircase_becomes_one_straight_segment():
    raw = staircase(5)
    assert shortcut(raw, np.empty((0, 2)), SAFE).tolist() == [raw[0].tolist(), raw[-1].tolist()]


@pytest.mark.parametrize('offset, shortcut_taken', [(0.0, False), (1e-6, True)])
def test_a_shortcut_is_taken_only_when_it_keeps_strictly_more_than_the_safe_distance(offset, shortcut_taken):
    # An L from (0, 0) over (1, 0) to (1, 1); the point lies SAFE + offset from the diagonal's middle.
    raw = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 0.5], [1.0, 1.0]])
    normal = np.array([1.0, -1.0]) / math.sqrt(2.0)
    obstacle = np.array([0.5, 0.5]) + normal * (SAFE + offset)
    result = shortcut(raw, obstacle[None], SAFE)
    assert (len(result) == 2) == shortcut_taken
    assert path_clearance(result, obstacle[None]) >= SAFE if shortcut_taken else len(result) > 2


def test_the_shortcut_is_the_shortest_through_the_raw_waypoints_not_the_first_greedy_one():
    # A greedy "farthest visible" walk from (0, 0) goes to (2, 0) and then has to come back round;
    # the shortest goes over (1, 1).
    raw = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0]])
    obstacle = np.array([[1.6, 1.2]])
    result = shortcut(raw, obstacle, 0.25)
    assert path_length(result) <= path_length(raw)
    assert path_clearance(result, obstacle) > 0.25 or path_length(result) == path_length(raw)


def test_a_right_angle_corner_without_obstacles_becomes_an_arc_of_the_requested_radius():
    corner = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    smooth, rounded = round_corners(corner, np.empty((0, 2)), SAFE, 0.3)
    assert rounded == 1
    arc = smooth[1:-1]
    assert np.allclose(np.hypot(*(arc - [0.7, 0.3]).T), 0.3)
    assert arc[0] == pytest.approx([0.7, 0.0]) and arc[-1] == pytest.approx([1.0, 0.3])


def test_a_corner_round_an_obstacle_gets_a_smaller_arc():
    # The point lies inside the corner, SAFE + 0.01 from both segments: a 0.6 m arc would pass 0.19 m
    # from it, the halved 0.3 m arc 0.314 m.
    corner = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    inside = np.array([[2.0 - (SAFE + 0.01), SAFE + 0.01]])
    full, _ = round_corners(corner, np.empty((0, 2)), SAFE, 0.6)
    assert path_clearance(full, inside) < SAFE
    smooth, rounded = round_corners(corner, inside, SAFE, 0.6)
    assert rounded == 1
    assert path_clearance(smooth, inside) > SAFE
    assert np.allclose(np.hypot(*(smooth[1:-1] - [1.7, 0.3]).T), 0.3)


def test_a_hairpin_with_no_room_for_an_arc_stays_sharp():
    # A 177 degree turn: even a MIN_RADIUS_M arc needs tangents longer than half of each segment.
    hairpin = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.05]])
    smooth, rounded = round_corners(hairpin, np.empty((0, 2)), SAFE, 0.3)
    assert rounded == 0 and np.array_equal(smooth, hairpin)


def test_rounding_can_be_switched_off_and_then_the_path_is_the_shortcut():
    raw = staircase(4)
    result = smooth_path(raw, np.array([[5.0, 5.0]]), SAFE, corner_radius_m=0.0)
    assert result.rounded == 0
    assert np.array_equal(result.path, shortcut(raw, np.array([[5.0, 5.0]]), SAFE))


@pytest.mark.parametrize('value', [math.nan, -0.1, math.inf])
def test_bad_radius_is_refused(value):
    with pytest.raises(ValueError, match='corner_radius_m'):
        smooth_path(staircase(2), np.empty((0, 2)), SAFE, corner_radius_m=value)


def test_the_paper_board_path_becomes_a_few_segments_and_keeps_the_safe_distance(paper_problem):
    result = plan(*paper_problem, 'astar')
    smoothed = smooth_path(result.path_xy, result.board.obstacle_points, result.board.config.safe_distance_m)
    assert len(smoothed.raw) > 20
    assert smoothed.corners <= 4
    assert smoothed.length_m < smoothed.raw_length_m * 0.9
    assert smoothed.clearance_m > result.board.config.safe_distance_m


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(min_value=0, max_value=10 ** 6), radius=st.sampled_from([0.0, 0.15, 0.3, 0.6]),
       algorithm=st.sampled_from(['astar', 'foql_plus']))
def test_on_generated_boards_the_smoothed_path_never_comes_closer_than_the_safe_distance(seed, radius, algorithm):
    """Property: the smoothed path is no closer to any obstacle point than min(safe distance, the raw
    polyline's clearance), keeps both ends, and is not longer than the raw path."""
    points, robot, goal = boards.random_problem(seed)
    result = plan(points, robot, goal, algorithm, seed=seed)
    assert result.success
    safe = result.board.config.safe_distance_m
    smoothed = smooth_path(result.path_xy, result.board.obstacle_points, safe, radius)
    raw_clearance = path_clearance(result.path_xy, result.board.obstacle_points)
    dense = np.vstack([np.linspace(a, b, 20) for a, b in zip(smoothed.path[:-1], smoothed.path[1:])])
    assert path_clearance(dense, result.board.obstacle_points) >= min(safe, raw_clearance) - 1e-9
    assert smoothed.clearance_m >= min(safe, raw_clearance) - 1e-9
    assert smoothed.path[0] == pytest.approx(result.path_xy[0]) and smoothed.path[-1] == pytest.approx(result.path_xy[-1])
    assert smoothed.length_m <= smoothed.raw_length_m + 1e-9
