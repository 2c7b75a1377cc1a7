"""When to give up on a goal: no progress along the route for a stated time, or over a stated number of plans.

Two measures, because a detour is progress that takes the robot away from the goal:
- along the route: the route is the avoidance path being followed and then the
  straight line from its end to the goal (or the straight line alone). The
  robot makes progress when the route's remaining length drops
  `min_improvement_m` below its best so far; a new plan starts a new route.
  The goal is given up when `timeout_s` of walking time passes without such
  progress (a robot held by the safety stop, or one that cannot follow its
  path). Walking time excludes the time spent inside the planner, so a slow
  plan on a loaded machine (or a simulator running many times faster than real
  time) does not use the budget up.
- toward the goal: `max_plans` plans in a row while the straight-line distance
  to the goal never drops `min_improvement_m` below its best (plans that lead
  round and round an enclosure). A detour (the narrow passage's way round a
  box, a wall's gap off the course) needs a few plans before it brings the
  robot closer; measuring the straight-line distance over time instead gave up
  on such a detour after 40 s.
- standing for moving bodies: while the obstacle monitor tells the robot to
  stand (or to walk out of a body's way) it owes no progress, so that time is
  not walking time; it has a budget of its own, `yield_timeout_s` since the
  last progress, so bodies that never leave the way (or a second publisher
  that keeps saying "yield") end the mission honestly. In patrol's lanes the
  robot stood for more than the walking budget (seed 6 of the bench at
  0508b82: "no progress for 40 s", no plan made).
While the controller says the robot is at the goal (`at_goal`), the budgets
start again: a robot that walked its avoidance path to the goal stands there,
and its route, measured along the finished path, stops shrinking.
The defaults were chosen against the shipped scenarios (README, "Honest ends").
"""
import math
from dataclasses import dataclass

import numpy as np

from nao_foql_planner.smoothing import path_length, rest_of_path
from nao_foql_planner.validation import require_positive


@dataclass(frozen=True)
class ProgressRules:
    min_improvement_m: float = 0.1
    timeout_s: float = 40.0
    max_plans: int = 20
    yield_timeout_s: float = 120.0

    def __post_init__(self):
        require_positive(self, ('min_improvement_m', 'timeout_s', 'yield_timeout_s'))
        if isinstance(self.max_plans, bool) or not isinstance(self.max_plans, int) or self.max_plans < 1:
            raise ValueError(f'max_plans must be an integer >= 1, got {self.max_plans!r}')


def route_remaining(robot_xy, path_xy, goal_xy) -> float:
    """Length of the route still to walk: the path from the robot's projection on it, then straight to the goal.

    Without a path (None or fewer than two points) it is the straight-line distance to the goal.
    """
    robot, goal = np.asarray(robot_xy, dtype=float), np.asarray(goal_xy, dtype=float)
    if path_xy is None or len(path_xy) < 2:
        return float(np.hypot(*(goal - robot)))
    path = np.asarray(path_xy, dtype=float)
    return path_length(rest_of_path(path, robot)) + float(np.hypot(*(goal - path[-1])))


class ProgressWatch:
    """Progress toward one goal; feed it poses, routes and plans, ask verdict()."""

    def __init__(self, goal_xy, rules: ProgressRules, t: float):
        self.goal = np.asarray(goal_xy, dtype=float)
        self.rules = rules
        self.best_route = math.inf       # shortest remaining route seen since the route began
        self.best_distance = math.inf    # closest straight-line approach to the goal
        self._since = t                  # when the route last got shorter by min_improvement_m (or began)
        self._excluded = 0.0             # time spent planning since then
        self._plans = 0                  # plans since the closest approach last improved
        self._stood = 0.0                # time told to stand since _since, up to the current stretch
        self._stand_from = self._stand_until = t   # the current stretch of yields heard (none yet)

    def update(self, robot_xy, route_m: float, t: float) -> None:
        """The robot at robot_xy, route_m of its route still to walk, at time t."""
        if route_m <= self.best_route - self.rules.min_improvement_m or self.best_route == math.inf:
            self.best_route = route_m
            self._restart(t)
        distance = float(np.hypot(*(np.asarray(robot_xy, dtype=float) - self.goal)))
        if distance <= self.best_distance - self.rules.min_improvement_m or self.best_distance == math.inf:
            self.best_distance, self._plans = distance, 0

    def _restart(self, t: float) -> None:
        """The time budgets run from t (a yield heard before t stands the robot after t for its hold)."""
        self._since, self._excluded, self._stood = t, 0.0, 0.0
        self._stand_from = max(self._stand_from, t)

    def new_route(self, t: float) -> None:
        """A plan gave a new route: its progress is measured from here."""
        self.best_route = math.inf
        self._restart(t)

    def at_goal(self, t: float) -> None:
        """The controller says the robot is at the goal (at t): there is no progress left to make, so both
        budgets start again from t. A robot standing at the goal is not stuck, however its finished route
        measures."""
        self._restart(t)
        self._plans = 0

    def planned(self, duration: float) -> None:
        """A plan was made, taking `duration` of the clock that update() and verdict() use."""
        self._excluded += max(duration, 0.0)
        self._plans += 1

    def yield_heard(self, t: float, hold_s: float) -> None:
        """The monitor said at t to stand for something moving (or to walk out of its way): the robot does so
        for hold_s from t, or until a later yield's hold ends. Yields must come in time order."""
        if t > self._stand_until:
            self._stood += max(self._stand_until - self._stand_from, 0.0)
            self._stand_from = max(t, self._since)
        self._stand_until = max(self._stand_until, t + hold_s)

    def standing(self, t: float) -> float:
        """Time told to stand since the budgets last started, up to t."""
        return self._stood + max(min(t, self._stand_until) - self._stand_from, 0.0)

    def verdict(self, t: float) -> str | None:
        """Why the goal is given up, or None while there is hope."""
        stood = self.standing(t)
        walking = t - self._since - self._excluded - stood
        if stood > self.rules.yield_timeout_s:
            return (f'{stood:.0f} s of standing for moving bodies without progress along the route (its '
                    f'remaining length stayed at {self.best_route:.2f} m or more, yield_timeout_s = '
                    f'{self.rules.yield_timeout_s:g} s)')
        if walking > self.rules.timeout_s:
            return (f'no progress along the route for {walking:.0f} s of walking (its remaining length stayed at '
                    f'{self.best_route:.2f} m or more, progress_timeout_s = {self.rules.timeout_s:g} s)')
        if self._plans >= self.rules.max_plans:
            return (f'{self._plans} plans in a row without getting closer to the goal (closest approach '
                    f'{self.best_distance:.2f} m; max_plans_without_progress = {self.rules.max_plans})')
        return None
