"""The fuzzy inference system that initialises FOQL's Q table (paper section 3.3.3).

Inputs: D, the distance from the robot in state s_i to the nearest obstacle
point (universe [0.3, 1.0] m), and DR = d1 - d2, how much the move s_i -> s_i'
shortens the distance to the target (universe [-0.1, 0.1] m; a 0.1 m move
changes it by at most 0.1). Output Y: singletons VS = 1, S = 4, M = 5, B = 10.
AND is the minimum; the output is the centroid of the singletons weighted by
the rule strengths (Eq. 8). Inputs outside a universe (infinite ones too) take
the membership at its nearest end.

The printed rule base of the paper is garbled (it lists "D is P and DR is NR"
twice and "D is N and DR is NR" twice). The complete 2 x 2 table used here is
the one the paper's explanation implies:

    P  (membership 1 at D = 0.3 falling to 0 at D = 1.0): the robot is moving
       along the obstacle's edge; N is its complement (away from obstacles).
    NR (membership 0 at DR = -0.1 rising to 1 at DR = 0.1): the move brings
       the robot nearer the target; FR is its complement (farther).

    D is P and DR is NR -> B   (skirting the obstacle towards the target: best)
    D is P and DR is FR -> M
    D is N and DR is NR -> S
    D is N and DR is FR -> VS  (in the open and moving away: worst)

Membership shapes, singletons and rules are data (`FuzzySystem`), so another
reading of the paper is a different `FuzzySystem`, not different code.
"""
from dataclasses import dataclass
from typing import Mapping

import numpy as np


@dataclass(frozen=True)
class PiecewiseLinear:
    """A membership function through the points (xs, ys), constant beyond the first and last x."""
    xs: tuple[float, ...]
    ys: tuple[float, ...]

    def __post_init__(self):
        xs, ys = np.asarray(self.xs, dtype=float), np.asarray(self.ys, dtype=float)
        if xs.ndim != 1 or len(xs) < 2 or xs.shape != ys.shape:
            raise ValueError(f'xs and ys must be equal-length sequences of at least 2 numbers, got {self.xs!r} and {self.ys!r}')
        if not (np.all(np.isfinite(xs)) and np.all(np.diff(xs) > 0)):
            raise ValueError(f'xs must be finite and strictly increasing, got {self.xs!r}')
        if not (np.all(np.isfinite(ys)) and np.all((ys >= 0) & (ys <= 1))):
            raise ValueError(f'ys must be memberships in [0, 1], got {self.ys!r}')

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.interp(x, self.xs, self.ys)


@dataclass(frozen=True)
class FuzzySystem:
    """Two-input zero-order Sugeno system: rules (distance set, progress set, output singleton name)."""
    distance_sets: Mapping[str, PiecewiseLinear]
    progress_sets: Mapping[str, PiecewiseLinear]
    outputs: Mapping[str, float]
    rules: tuple[tuple[str, str, str], ...]

    def __post_init__(self):
        if not self.rules:
            raise ValueError('rules must hold at least one (distance set, progress set, output) rule, got none')
        for rule in self.rules:
            if len(rule) != 3:
                raise ValueError(f'each rule must be (distance set, progress set, output), got {rule!r}')
            distance_set, progress_set, output = rule
            for name, table, what in ((distance_set, self.distance_sets, 'distance_sets'),
                                      (progress_set, self.progress_sets, 'progress_sets'),
                                      (output, self.outputs, 'outputs')):
                if name not in table:
                    raise ValueError(f'rule {rule!r} names {name!r}, expected one of {what} {sorted(table)}')
        for name, value in self.outputs.items():
            if not np.isfinite(value):
                raise ValueError(f'outputs[{name!r}] must be finite, got {value!r}')

    def evaluate(self, distance: np.ndarray, progress: np.ndarray) -> np.ndarray:
        """Crisp output Y for (broadcastable) arrays of D and DR: Eq. 8, the weighted centroid of the singletons."""
        distance, progress = np.broadcast_arrays(np.asarray(distance, dtype=float), np.asarray(progress, dtype=float))
        if np.any(np.isnan(distance)) or np.any(np.isnan(progress)):
            raise ValueError('distance and progress must be numbers, got NaN')
        weighted = np.zeros(distance.shape)
        total = np.zeros(distance.shape)
        for distance_set, progress_set, output in self.rules:
            strength = np.minimum(self.distance_sets[distance_set](distance), self.progress_sets[progress_set](progress))
            weighted += strength * self.outputs[output]
            total += strength
        if np.any(total <= 0):
            raise ValueError('no rule fires for some (distance, progress) inputs: the sets do not cover the universes')
        return weighted / total


DISTANCE_UNIVERSE_M = (0.3, 1.0)
PROGRESS_UNIVERSE_M = (-0.1, 0.1)

PAPER_FIS = FuzzySystem(
    distance_sets={'P': PiecewiseLinear(DISTANCE_UNIVERSE_M, (1.0, 0.0)),
                   'N': PiecewiseLinear(DISTANCE_UNIVERSE_M, (0.0, 1.0))},
    progress_sets={'NR': PiecewiseLinear(PROGRESS_UNIVERSE_M, (0.0, 1.0)),
                   'FR': PiecewiseLinear(PROGRESS_UNIVERSE_M, (1.0, 0.0))},
    outputs={'VS': 1.0, 'S': 4.0, 'M': 5.0, 'B': 10.0},
    rules=(('P', 'NR', 'B'), ('P', 'FR', 'M'), ('N', 'NR', 'S'), ('N', 'FR', 'VS')),
)
