"""When to give up on a goal: no progress toward it for a stated time, or over a stated number of plans.

The robot makes progress when its distance to the goal drops `min_improvement_m`
below the best distance so far. The budget counts simulated (or robot) time
while the robot could walk: time spent inside the planner is excluded, so a
slow plan on a loaded machine (or a simulator running many times faster than
real time) does not use the budget up. A goal is given up when
- `timeout_s` of such time passes without progress, or
- `max_plans` plans in a row are made without progress between them
(avoidance of one obstacle leading back to the same place).
The defaults were chosen against the shipped scenarios (README, "Honest ends"):
the longest stretch without progress on a solvable one is a detour along a wall
toward a gap off the course.
"""
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ProgressRules:
    min_improvement_m: float = 0.1
    timeout_s: float = 40.0
    max_plans: int = 20

    def __post_init__(self):
        for name in ('min_improvement_m', 'timeout_s'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value)
                                                                                     and value > 0.0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
        if isinstance(self.max_plans, bool) or not isinstance(self.max_plans, int) or self.max_plans < 1:
            raise ValueError(f'max_plans must be an integer >= 1, got {self.max_plans!r}')


class ProgressWatch:
    """Progress toward one goal; feed it poses and plans, ask verdict()."""

    def __init__(self, goal_xy, rules: ProgressRules, t: float):
        self.goal = np.asarray(goal_xy, dtype=float)
        self.rules = rules
        self.best = math.inf
        self._since = t            # when the best distance was last improved
        self._excluded = 0.0       # time spent planning since then
        self._plans = 0            # plans made since then

    def update(self, robot_xy, t: float) -> None:
        distance = float(np.hypot(*(np.asarray(robot_xy, dtype=float) - self.goal)))
        if distance <= self.best - self.rules.min_improvement_m or self.best == math.inf:
            self.best = distance
            self._since, self._excluded, self._plans = t, 0.0, 0

    def planned(self, duration: float) -> None:
        """A plan was made, taking `duration` of the clock that update() and verdict() use."""
        self._excluded += max(duration, 0.0)
        self._plans += 1

    def verdict(self, t: float) -> str | None:
        """Why the goal is given up, or None while there is hope."""
        walking = t - self._since - self._excluded
        if walking > self.rules.timeout_s:
            return (f'no progress toward the goal for {walking:.0f} s (closest approach {self.best:.2f} m, not '
                    f'improved by {self.rules.min_improvement_m:g} m within progress_timeout_s = '
                    f'{self.rules.timeout_s:g} s)')
        if self._plans >= self.rules.max_plans:
            return (f'{self._plans} plans in a row without progress toward the goal (closest approach '
                    f'{self.best:.2f} m; max_plans_without_progress = {self.rules.max_plans})')
        return None
