"""Giving up on a goal (nao_foql_planner.progress) exactly at its budgets."""
import math

import pytest

from nao_foql_planner.progress import ProgressRules, ProgressWatch

RULES = ProgressRules(min_improvement_m=0.1, timeout_s=40.0, max_plans=10)


def watch_at(distance, t=0.0):
    watch = ProgressWatch((distance, 0.0), RULES, t)
    watch.update((0.0, 0.0), t)
    return watch


def test_the_timeout_fires_just_after_the_budget_not_at_it():
    watch = watch_at(3.0)
    assert watch.verdict(40.0) is None
    reason = watch.verdict(40.001)
    assert reason is not None and 'no progress' in reason and '3.00 m' in reason


def test_an_improvement_of_exactly_the_minimum_restarts_the_budget():
    watch = watch_at(3.0)
    watch.update((0.1, 0.0), 30.0)     # 2.9 m: 0.1 m better
    assert watch.verdict(69.0) is None
    assert watch.verdict(70.001) is not None


def test_a_smaller_improvement_does_not_count():
    watch = watch_at(3.0)
    watch.update((0.0999, 0.0), 30.0)
    assert watch.verdict(40.001) is not None


def test_time_spent_planning_is_not_walking_time():
    watch = watch_at(3.0)
    watch.planned(15.0)
    assert watch.verdict(55.0) is None       # 55 s on the clock, 40 s of walking
    assert watch.verdict(55.001) is not None


def test_plans_without_progress_give_up_at_the_limit():
    watch = watch_at(3.0)
    for _ in range(9):
        watch.planned(0.0)
    assert watch.verdict(1.0) is None
    watch.planned(0.0)
    assert 'plans in a row' in watch.verdict(1.0)


def test_progress_resets_the_plan_count():
    watch = watch_at(3.0)
    for _ in range(9):
        watch.planned(0.0)
    watch.update((0.5, 0.0), 2.0)
    watch.planned(0.0)
    assert watch.verdict(2.0) is None


def test_moving_away_is_not_progress():
    watch = watch_at(3.0)
    watch.update((-1.0, 0.0), 10.0)
    assert watch.verdict(40.001) is not None
    assert watch.best == pytest.approx(3.0)


@pytest.mark.parametrize('field, value', [('min_improvement_m', 0.0), ('timeout_s', math.nan), ('max_plans', 0),
                                          ('max_plans', 2.5)])
def test_bad_rules_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ProgressRules(**{field: value})
