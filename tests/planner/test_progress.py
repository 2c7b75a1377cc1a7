"""Giving up on a goal (nao_foql_planner.progress) exactly at its budgets."""
import math

import pytest

from nao_foql_planner.progress import ProgressRules, ProgressWatch, route_remaining

RULES = ProgressRules(min_improvement_m=0.1, timeout_s=40.0, max_plans=10,
                      yield_timeout_s=100.0)  # stated here, not the defaults
HOLD = 0.25
GOAL = (3.0, 0.0)


def watch_at(route, t=0.0):
    watch = ProgressWatch(GOAL, RULES, t)
    watch.update((0.0, 0.0), route, t)
    return watch


def test_the_route_is_the_path_from_the_robot_then_the_straight_line():
    path = [(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
    assert route_remaining((0.0, 0.5), path, GOAL) == pytest.approx(0.5 + 1.0 + math.hypot(2.0, 1.0))
    assert route_remaining((0.2, 0.9), path, GOAL) == pytest.approx(0.8 + math.hypot(2.0, 1.0))  # projected
    assert route_remaining((1.0, 0.0), None, GOAL) == pytest.approx(2.0)
    assert route_remaining((1.0, 0.0), [(0.5, 0.5)], GOAL) == pytest.approx(2.0)


def test_the_timeout_fires_just_after_the_budget_not_at_it():
    watch = watch_at(3.0)
    assert watch.verdict(40.0) is None
    reason = watch.verdict(40.001)
    assert reason is not None and 'no progress along the route' in reason and '3.00 m' in reason


def test_an_improvement_of_exactly_the_minimum_restarts_the_budget():
    watch = watch_at(3.0)
    watch.update((0.1, 0.0), 2.9, 30.0)
    assert watch.verdict(69.0) is None
    assert watch.verdict(70.001) is not None


def test_a_smaller_improvement_does_not_count():
    watch = watch_at(3.0)
    watch.update((0.0999, 0.0), 2.9001, 30.0)
    assert watch.verdict(40.001) is not None


def test_time_spent_planning_is_not_walking_time():
    watch = watch_at(3.0)
    watch.planned(15.0)
    assert watch.verdict(55.0) is None       # 55 s on the clock, 40 s of walking
    assert watch.verdict(55.001) is not None


def hear_yields(watch, start, end, period=0.05):
    """A yield every period from start to end (inclusive), as the planner hears the monitor's."""
    for k in range(round((end - start) / period) + 1):
        watch.yield_heard(start + k * period, HOLD)


def test_time_spent_standing_for_moving_bodies_is_not_walking_time():
    """Found in the bench: patrol seed 6 stood for the bodies in its lane until "no progress for 40 s of
    walking", no plan made: the progress budget counted the time it was told to stand."""
    watch = watch_at(3.0)
    hear_yields(watch, 0.0, 19.75)               # stands from 0 to 20 s (the last yield holds 0.25 s)
    assert watch.verdict(60.0) is None           # 60 s on the clock, 40 s of walking
    assert watch.verdict(60.001) is not None


def test_a_watch_with_no_pose_yet_still_counts_its_budgets():
    watch = ProgressWatch(GOAL, RULES, 5.0)
    watch.yield_heard(6.0, HOLD)
    assert watch.verdict(45.25) is None
    assert watch.verdict(45.251) is not None


def test_yields_heard_apart_count_only_their_hold():
    watch = watch_at(3.0)
    for t in (0.0, 1.0, 2.0, 3.0):               # four lone yields: 4 x 0.25 s standing
        watch.yield_heard(t, HOLD)
    assert watch.verdict(41.0) is None
    assert watch.verdict(41.001) is not None


def test_standing_for_moving_bodies_has_its_own_budget():
    """Bodies that never leave the way (or a rogue publisher saying yield) must not hold the robot forever."""
    watch = watch_at(3.0)
    hear_yields(watch, 0.0, 99.75)
    assert watch.verdict(100.0) is None          # exactly the budget
    hear_yields(watch, 99.8, 110.0)
    reason = watch.verdict(100.01)
    assert reason is not None and 'standing for moving bodies' in reason and 'yield_timeout_s = 100 s' in reason


def test_progress_restarts_the_standing_budget_too():
    watch = watch_at(3.0)
    hear_yields(watch, 0.0, 60.0)
    watch.update((0.1, 0.0), 2.9, 60.0)          # progress among the yields (walking out of a lane)
    hear_yields(watch, 60.05, 170.0)
    assert watch.verdict(160.0) is None          # 100 s of standing since the progress at 60 s
    assert watch.verdict(160.01) is not None


def test_a_robot_at_the_goal_owes_no_standing_budget():
    watch = watch_at(3.0)
    hear_yields(watch, 0.0, 90.0)
    watch.at_goal(90.0)
    hear_yields(watch, 90.05, 200.0)
    assert watch.verdict(190.0) is None
    assert watch.verdict(190.01) is not None


def test_a_detour_away_from_the_goal_is_progress_along_its_route():
    watch = watch_at(3.0)
    watch.planned(0.0)
    watch.new_route(1.0)
    for k in range(60):                      # walking a 6 m detour that first leads away from the goal
        watch.update((-0.05 * k, 0.0), 6.0 - 0.1 * k, 1.0 + k)
    assert watch.verdict(60.0) is None


def test_a_new_route_restarts_the_time_budget():
    watch = watch_at(3.0)
    watch.new_route(35.0)
    watch.update((0.0, 0.0), 3.5, 35.0)
    assert watch.verdict(75.0) is None
    assert watch.verdict(75.001) is not None


def test_plans_without_getting_closer_give_up_at_the_limit():
    watch = watch_at(3.0)
    for k in range(9):
        watch.planned(0.0)
        watch.new_route(float(k))
        watch.update((0.0, 0.05), 3.0, float(k))  # 0.0004 m closer: not progress
    assert watch.verdict(10.0) is None
    watch.planned(0.0)
    assert '10 plans in a row' in watch.verdict(10.0)


def test_getting_closer_resets_the_plan_count():
    watch = watch_at(3.0)
    for _ in range(9):
        watch.planned(0.0)
    watch.update((0.1, 0.0), 2.9, 2.0)           # exactly 0.1 m closer
    watch.planned(0.0)
    assert watch.verdict(2.0) is None
    assert watch.best_distance == pytest.approx(2.9)


def test_a_robot_at_the_goal_is_not_given_up_and_the_budget_runs_again_once_it_is_not():
    """Found live: a robot standing at the goal after its avoidance path (bringup without --until-goal) was given
    up 40 s later, its remaining route measured along the path it had finished (0.47 m, not 0)."""
    watch = watch_at(0.47)
    for _ in range(3):
        watch.planned(0.0)
    for t in range(0, 121):
        watch.update((2.96, 0.0), 0.47, float(t))
        watch.at_goal(float(t))
    assert watch.verdict(120.0) is None
    assert watch.verdict(160.0) is None          # 40 s after the controller last said it is at the goal
    assert watch.verdict(160.001) is not None
    for _ in range(9):
        watch.planned(0.0)
    assert watch.verdict(150.0) is None          # the plan count restarted at the goal too
    watch.planned(0.0)
    assert '10 plans in a row' in watch.verdict(150.0)


@pytest.mark.parametrize('field, value', [('min_improvement_m', 0.0), ('timeout_s', math.nan), ('max_plans', 0),
                                          ('max_plans', 2.5), ('yield_timeout_s', 0.0),
                                          ('yield_timeout_s', math.inf)])
def test_bad_rules_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ProgressRules(**{field: value})
