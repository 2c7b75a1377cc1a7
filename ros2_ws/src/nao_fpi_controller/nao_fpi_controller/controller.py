"""Fractional-order PI^alpha controller on the three robot-frame pose errors.

Paper Eq. 9: u = kp * e + ki * I^alpha e, with G(s) = kp + ki / s^alpha and
kp = 0.9, ki = 0.1, alpha = 0.1, acting on e = x_D - x_R. Each axis
(longitudinal [m], lateral [m], heading [rad]) has its own gains and order and
drives one command component (vx [m/s], vy [m/s], wz [rad/s]).

The output (feed-forward + correction) is saturated per axis. Anti-windup is
conditional integration: on an axis whose output is saturated and whose error
pushes further into the limit, a zero is stored in the integrator's history
instead of the error, so the integral does not keep growing (for alpha = 1 it
stays exactly constant).
"""
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

from .fractional import FractionalIntegrator, check_alpha

AXES = ('longitudinal', 'lateral', 'heading')
NODE_PARAMETER_RANGE = (0.0, 2.0)
DEFAULT_SAMPLE_TIME_S = 0.1
# 30 s covers a whole paper-scenario run (measured accuracy-vs-length table in docs/fpi.md).
DEFAULT_MEMORY_S = 30.0
DEFAULT_MEMORY_LENGTH = round(DEFAULT_MEMORY_S / DEFAULT_SAMPLE_TIME_S)


@dataclass(frozen=True)
class AxisGains:
    """Gains and fractional order of one axis (kp in 1/s, ki in 1/s^(1+alpha))."""

    kp: float
    ki: float
    alpha: float

    def __post_init__(self):
        for name in ('kp', 'ki'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} must be a finite number >= 0, got {value!r}')
        check_alpha(self.alpha)


PAPER_GAINS = AxisGains(kp=0.9, ki=0.1, alpha=0.1)  # Eq. 9


def check_node_parameter(name: str, value: float) -> float:
    """Return value if it lies in the open interval (0, 2) the node accepts for gains and alpha."""
    low, high = NODE_PARAMETER_RANGE
    if isinstance(value, bool) or not (isinstance(value, (int, float)) and np.isfinite(value) and low < value < high):
        raise ValueError(f'parameter {name} must be a number in ({low:g}, {high:g}), got {value!r}')
    return float(value)


class ControllerOutput(NamedTuple):
    """One controller step: the saturated command and the PI^alpha correction that went into it."""

    command: np.ndarray
    correction: np.ndarray


class FractionalPIController:
    """PI^alpha on [longitudinal, lateral, heading] errors with saturation and anti-windup."""

    def __init__(self, gains: Sequence[AxisGains] = (PAPER_GAINS,) * 3, sample_time: float = DEFAULT_SAMPLE_TIME_S,
                 memory_length: int = DEFAULT_MEMORY_LENGTH, output_lower=None, output_upper=None):
        gains = tuple(gains)
        if len(gains) != len(AXES) or not all(isinstance(g, AxisGains) for g in gains):
            raise ValueError(f'gains must be {len(AXES)} AxisGains ({", ".join(AXES)}), got {gains!r}')
        self.gains = gains
        self._kp = np.array([g.kp for g in gains])
        self._ki = np.array([g.ki for g in gains])
        self._integrator = FractionalIntegrator([g.alpha for g in gains], sample_time, memory_length)
        self._lower = self._bounds('output_lower', output_lower, -np.inf)
        self._upper = self._bounds('output_upper', output_upper, np.inf)
        if np.any(self._lower > 0.0) or np.any(self._upper < 0.0):
            raise ValueError(f'output bounds must contain zero, got lower {self._lower} upper {self._upper}')

    @staticmethod
    def _bounds(name: str, value, default: float) -> np.ndarray:
        if value is None:
            return np.full(len(AXES), default)
        bounds = np.asarray(value, dtype=float)
        if bounds.shape != (len(AXES),) or np.any(np.isnan(bounds)):
            raise ValueError(f'{name} must be {len(AXES)} numbers, got {value!r}')
        return bounds

    @property
    def sample_time(self) -> float:
        return self._integrator.sample_time

    @property
    def memory_length(self) -> int:
        return self._integrator.memory_length

    def reset(self) -> None:
        """Forget the error history (a new path arrived or the goal was reached)."""
        self._integrator.reset()

    def step(self, error, feedforward=None) -> ControllerOutput:
        """Advance one sample: return clip(feedforward + kp e + ki I^alpha e) and the correction."""
        error = np.asarray(error, dtype=float)
        if error.shape != (len(AXES),) or not np.all(np.isfinite(error)):
            raise ValueError(f'error must be {len(AXES)} finite values ({", ".join(AXES)}), got {error!r}')
        if feedforward is None:
            feedforward = np.zeros(len(AXES))
        else:
            feedforward = np.asarray(feedforward, dtype=float)
            if feedforward.shape != (len(AXES),) or not np.all(np.isfinite(feedforward)):
                raise ValueError(f'feedforward must be {len(AXES)} finite values, got {feedforward!r}')
        past = self._integrator.history_term()
        step_gain = self._integrator.step_gain
        total = feedforward + self._kp * error + self._ki * (past + step_gain * error)
        winding = ((total > self._upper) & (error > 0.0)) | ((total < self._lower) & (error < 0.0))
        stored = np.where(winding, 0.0, error)
        self._integrator.push(stored)
        correction = self._kp * error + self._ki * (past + step_gain * stored)
        command = np.clip(feedforward + correction, self._lower, self._upper)
        return ControllerOutput(command, correction)
