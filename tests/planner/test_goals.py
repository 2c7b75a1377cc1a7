"""The one goal rule (nao_foql_planner.goals) at its edges."""
import math

import numpy as np
import pytest

from nao_foql_planner.goals import GoalRejected, GoalRules, check_goal, goal_in_map, same_goal

IDENTITY = (0.0, 0.0, 0.0, 1.0)
RULES = GoalRules(max_distance_m=20.0, safe_distance_m=0.32)


def test_a_map_goal_is_taken_as_it_is():
    np.testing.assert_allclose(goal_in_map('map', (2.0, -1.0, 0.0), IDENTITY), [2.0, -1.0])


@pytest.mark.parametrize('frame', ['', 'world', 'laser', 'Map'])
def test_other_frames_are_refused_with_the_frame_named(frame):
    with pytest.raises(GoalRejected, match='empty' if not frame else f'"{frame}"'):
        goal_in_map(frame, (2.0, 0.0, 0.0), IDENTITY)


@pytest.mark.parametrize('position, orientation', [
    ((math.nan, 0.0, 0.0), IDENTITY), ((2.0, math.inf, 0.0), IDENTITY), ((2.0, 0.0, -math.inf), IDENTITY),
    ((2.0, 0.0, 0.0), (0.0, 0.0, math.nan, 1.0))])
def test_non_finite_values_are_refused(position, orientation):
    with pytest.raises(GoalRejected, match='non-finite'):
        goal_in_map('map', position, orientation)


def test_a_base_link_goal_is_relative_to_the_robot():
    robot = (1.0, 2.0, math.pi / 2)
    np.testing.assert_allclose(goal_in_map('base_link', (1.0, 0.0, 0.0), IDENTITY, robot_pose=robot), [1.0, 3.0],
                               atol=1e-12)


def test_an_odom_goal_goes_through_the_map_to_odom_correction():
    odom_in_map = (0.5, 0.0, math.pi)
    np.testing.assert_allclose(goal_in_map('odom', (1.0, 0.0, 0.0), IDENTITY, odom_in_map=odom_in_map),
                               [-0.5, 0.0], atol=1e-12)


@pytest.mark.parametrize('frame, missing', [('base_link', '/slam/pose'), ('odom', '/slam/map_to_odom')])
def test_a_relative_goal_without_its_reference_is_refused(frame, missing):
    with pytest.raises(GoalRejected, match=missing):
        goal_in_map(frame, (1.0, 0.0, 0.0), IDENTITY)


def test_range_is_inclusive_at_the_limit_and_measured_from_the_robot():
    check_goal((21.0, 0.0), (1.0, 0.0), math.inf, RULES)  # exactly 20 m from the robot
    with pytest.raises(GoalRejected, match='20.0001 m from the robot'):
        check_goal((21.0001, 0.0), (1.0, 0.0), math.inf, RULES)


def test_range_is_measured_from_the_start_while_no_pose_is_known():
    check_goal((20.0, 0.0), None, math.inf, RULES)
    with pytest.raises(GoalRejected, match='start pose'):
        check_goal((20.01, 0.0), None, math.inf, RULES)


def test_a_huge_goal_is_refused():
    with pytest.raises(GoalRejected, match='1e\\+09 m'):
        check_goal((1e9, 0.0), (0.0, 0.0), math.inf, RULES)


def test_the_danger_area_is_closed_at_the_safe_distance():
    check_goal((2.0, 0.0), (0.0, 0.0), 0.3201, RULES)
    with pytest.raises(GoalRejected, match='danger area'):
        check_goal((2.0, 0.0), (0.0, 0.0), 0.32, RULES)


def test_the_same_goal_again_is_recognised_within_the_tolerance():
    current = np.array([2.0, 0.0])
    assert same_goal((2.01, 0.0), current, RULES)
    assert not same_goal((2.0101, 0.0), current, RULES)
    assert not same_goal((2.0, 0.0), None, RULES)


@pytest.mark.parametrize('field', ['max_distance_m', 'safe_distance_m', 'duplicate_tolerance_m'])
@pytest.mark.parametrize('value', [0.0, -1.0, math.nan, math.inf, True])
def test_bad_rules_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        GoalRules(**{field: value})
