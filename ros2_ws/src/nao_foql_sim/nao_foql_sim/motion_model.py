"""The paper's motion model (Eq. 1): R_t = R_{t-1} + u_t + n_t.

The paper gives n_t ~ N(0, q^2) per component without saying what one step is.
Its steps are checkerboard moves of 0.1 m, so q is taken as the standard
deviation per 0.1 m of travel. For an increment of any size the variance is
scaled by its travel, so the drift accumulated over a path does not depend on
the control rate (a per-control-step q would make a 50 Hz walker drift five
times more than a 10 Hz one over the same path). Turning counts as travel at
0.1 m per rad, so turning in place drifts as well.
"""
import numpy as np

REFERENCE_STEP_M = 0.1
TURN_TRAVEL_M_PER_RAD = 0.1


def travel(increment: np.ndarray) -> np.ndarray:
    """Travel of increment(s) [dx, dy, dtheta] in metres (last axis of length 3)."""
    increment = np.asarray(increment, dtype=float)
    return np.hypot(increment[..., 0], increment[..., 1]) + TURN_TRAVEL_M_PER_RAD * np.abs(increment[..., 2])


def noise_std(increment: np.ndarray, q: float) -> np.ndarray:
    """Per-component standard deviation of n_t for increment(s) [dx, dy, dtheta]."""
    if not np.isfinite(q) or q < 0.0:
        raise ValueError(f'q must be a finite number >= 0, got {q!r}')
    return q * np.sqrt(travel(increment) / REFERENCE_STEP_M)


def noisy_increment(increment: np.ndarray, q: float, rng: np.random.Generator) -> np.ndarray:
    """Return u_t + n_t (Eq. 1) for increment(s) u_t = [dx, dy, dtheta] in the map frame."""
    increment = np.asarray(increment, dtype=float)
    std = noise_std(increment, q)
    return increment + rng.normal(size=increment.shape) * std[..., None]
