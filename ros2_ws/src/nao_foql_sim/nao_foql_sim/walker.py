"""Kinematic omnidirectional walking by velocity, as ALMotion.move does, with the paper's drift.

Each control step the clamped body-frame command is integrated twice:
- the believed pose (odometry, `odom` frame, starting at (0, 0, 0)) with the
  command exactly, as a real NAO's dead reckoning integrates what it meant to do;
- the true pose (world frame, starting at the scenario's start) with the same
  increment plus the paper's Gaussian noise n_t (Eq. 1, motion_model.py), so
  the truth drifts from the odometry as a real NAO's does.
No command for `command_timeout_s` stops the robot, as on the real robot.
"""
from dataclasses import dataclass
from math import isfinite
from typing import NamedTuple

import numpy as np

from nao_foql_sim.gait import STEP_PERIOD_S, GaitAnimator
from nao_foql_sim.motion_model import noisy_increment

# Footstep limits of NAO's walk (ALMotion move config maxima, also used by the
# ROS nao_driver footstep clipping): MaxStepX 0.08 m forward, 0.04 m backward,
# MaxStepY 0.16 m foot separation over the nominal 0.10 m (2 x HipOffsetY),
# MaxStepTheta 0.5 rad. One footstep per STEP_PERIOD_S (0.5 s, nao_driver's
# STEP_TIME); sideways and turning move every second step only.
MAX_STEP_FORWARD_M = 0.08
MAX_STEP_BACKWARD_M = 0.04
MAX_STEP_SIDEWAYS_M = 0.16 - 0.10
MAX_STEP_TURN_RAD = 0.5


@dataclass(frozen=True)
class WalkLimits:
    """NAO's body-frame velocity limits; every command is clamped to them axis by axis."""

    max_forward: float = MAX_STEP_FORWARD_M / STEP_PERIOD_S          # 0.16 m/s
    max_backward: float = MAX_STEP_BACKWARD_M / STEP_PERIOD_S        # 0.08 m/s
    max_sideways: float = MAX_STEP_SIDEWAYS_M / (2 * STEP_PERIOD_S)  # 0.06 m/s
    max_turn: float = MAX_STEP_TURN_RAD / (2 * STEP_PERIOD_S)        # 0.5 rad/s

    def __post_init__(self):
        for name in ('max_forward', 'max_backward', 'max_sideways', 'max_turn'):
            value = getattr(self, name)
            if not (isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')

    def clamp(self, vx: float, vy: float, wz: float) -> np.ndarray:
        """The command [vx, vy, wz] the robot will actually walk."""
        return np.array([
            min(max(vx, -self.max_backward), self.max_forward),
            min(max(vy, -self.max_sideways), self.max_sideways),
            min(max(wz, -self.max_turn), self.max_turn),
        ])


class PlanarState(NamedTuple):
    """A planar pose (x, y, yaw) with its body-frame velocity (vx, vy, wz)."""

    x: float
    y: float
    yaw: float
    vx: float
    vy: float
    wz: float


def wrap_angle(angle: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def body_increment(velocity: np.ndarray, dt: float) -> np.ndarray:
    """Exact displacement [dx, dy, dtheta] in the start-of-step body frame for a constant body twist."""
    vx, vy, wz = velocity
    theta = wz * dt
    if abs(theta) < 1e-6:
        along, across = 1.0 - theta * theta / 6.0, theta / 2.0
    else:
        along, across = np.sin(theta) / theta, (1.0 - np.cos(theta)) / theta
    return np.array([dt * (vx * along - vy * across), dt * (vx * across + vy * along), theta])


def rotate(vector_xy: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * vector_xy[0] - s * vector_xy[1], s * vector_xy[0] + c * vector_xy[1]])


class Walker:
    """The walking NAO's true and believed planar motion, its command watchdog and its gait."""

    def __init__(self, start_xy_yaw, motion_noise_q: float, rng: np.random.Generator,
                 limits: WalkLimits = WalkLimits(), command_timeout_s: float = 0.5):
        if not (isfinite(command_timeout_s) and command_timeout_s > 0.0):
            raise ValueError(f'command_timeout_s must be a finite number > 0, got {command_timeout_s!r}')
        if not (isfinite(motion_noise_q) and motion_noise_q >= 0.0):
            raise ValueError(f'motion_noise_q must be a finite number >= 0, got {motion_noise_q!r}')
        start = np.asarray(start_xy_yaw, dtype=float)
        if start.shape != (3,) or not np.all(np.isfinite(start)):
            raise ValueError(f'start_xy_yaw must be three finite numbers (x, y, yaw), got {start_xy_yaw!r}')
        self.limits = limits
        self.motion_noise_q = float(motion_noise_q)
        self.command_timeout_s = float(command_timeout_s)
        self._rng = rng
        self._true_pose = start.copy()
        self._true_pose[2] = wrap_angle(start[2])
        self._odom_pose = np.zeros(3)
        self._true_velocity = np.zeros(3)
        self._command = np.zeros(3)
        self._command_time = -np.inf
        self._walking = np.zeros(3)
        self.gait = GaitAnimator()

    def command(self, vx: float, vy: float, wz: float, t: float) -> None:
        """Accept a velocity command (body frame, m/s and rad/s) received at sim time t."""
        for name, value in (('vx', vx), ('vy', vy), ('wz', wz), ('t', t)):
            if not isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
        self._command = self.limits.clamp(vx, vy, wz)
        self._command_time = float(t)

    def advance(self, t: float, dt: float) -> None:
        """Walk from sim time t for dt seconds."""
        if not (isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt must be a finite number > 0, got {dt!r}')
        if t - self._command_time > self.command_timeout_s:
            self._command = np.zeros(3)
        self._walking = self._command
        increment = body_increment(self._walking, dt)

        odom_yaw = self._odom_pose[2]
        self._odom_pose = self._odom_pose + np.array([*rotate(increment[:2], odom_yaw), increment[2]])
        self._odom_pose[2] = wrap_angle(self._odom_pose[2])

        true_yaw = self._true_pose[2]
        commanded_world = np.array([*rotate(increment[:2], true_yaw), increment[2]])
        true_world = noisy_increment(commanded_world, self.motion_noise_q, self._rng)  # Eq. 1
        self._true_pose = self._true_pose + true_world
        self._true_pose[2] = wrap_angle(self._true_pose[2])
        self._true_velocity = np.array([*rotate(true_world[:2], -true_yaw), true_world[2]]) / dt

        self.gait.advance(dt, *self._walking)

    def odometry(self) -> PlanarState:
        """Believed pose in the odom frame (origin = start pose) and the commanded body velocity."""
        return PlanarState(*(float(value) for value in (*self._odom_pose, *self._walking)))

    def ground_truth(self) -> PlanarState:
        """True pose in the world (scenario) frame and the true body velocity of the last step."""
        return PlanarState(*(float(value) for value in (*self._true_pose, *self._true_velocity)))

    def joint_positions(self) -> np.ndarray:
        return self.gait.joint_positions()
