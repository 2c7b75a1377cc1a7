"""NAO walking velocity limits for commands sent to ALMotion.move (vx, vy, wz in base_link).

Derived from the NAOqi 2.x ALMotion "Move config" gait-protection maxima
(doc.aldebaran.com/2-5/naoqi/motion/control-walk.html): MaxStepX 0.080 m
(default 0.040), MaxStepY 0.160 m (minimum 0.101, i.e. the ~0.10 m foot
separation), MaxStepTheta 0.524 rad, with the ROS nao_driver footstep clipping
(backward -0.040 m, turn 0.5 rad, one footstep per 0.5 s, its STEP_TIME). The
forward step moves the body every step; a sideways or turning step only every
second step (the trailing foot closes up, the inner foot's turn is limited):

    forward   0.080 / 0.5 s               = 0.16 m/s
    backward  0.040 / 0.5 s               = 0.08 m/s
    lateral   (0.160 - 0.10) / (2 * 0.5 s) = 0.06 m/s
    yaw rate  0.5 / (2 * 0.5 s)           = 0.5 rad/s

These are the simulator's limits too (nao_foql_sim.walker), so the controller
never asks for more than the simulated robot executes. NAOqi's shortest step
period (0.42 s) would allow about 20 % more. The default gait (MaxStepX 0.040 m)
walks at 0.08-0.095 m/s, the usual 0.1 m/s; a robot bridge must raise the move
config to the maxima for faster commands to take effect.
"""
from dataclasses import dataclass

import numpy as np

DEFAULT_WALKING_SPEED_MPS = 0.1


@dataclass(frozen=True)
class WalkLimits:
    """Per-axis bounds of a base_link velocity command [vx, vy, wz]."""

    max_forward_mps: float = 0.16
    max_backward_mps: float = 0.08
    max_lateral_mps: float = 0.06
    max_yaw_rate_rps: float = 0.5

    def __post_init__(self):
        for name in ('max_forward_mps', 'max_backward_mps', 'max_lateral_mps', 'max_yaw_rate_rps'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds [vx, vy, wz]."""
        return np.array([-self.max_backward_mps, -self.max_lateral_mps, -self.max_yaw_rate_rps])

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds [vx, vy, wz]."""
        return np.array([self.max_forward_mps, self.max_lateral_mps, self.max_yaw_rate_rps])

    def clamp_walking_speed(self, speed: float) -> float:
        """Return a path-following speed within (0, max forward], rejecting non-positive values."""
        if not (np.isfinite(speed) and speed > 0.0):
            raise ValueError(f'walking speed must be a finite number > 0 m/s, got {speed!r}')
        return min(float(speed), self.max_forward_mps)


NAO_WALK_LIMITS = WalkLimits()
