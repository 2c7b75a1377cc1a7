"""A plausible walking animation for the kinematic NAO, so /joint_states and the GUI look like walking.

The base is moved kinematically (walker.py); these joint angles do not move it.
They follow the command: one step per STEP_PERIOD_S, stride, sideways and
turning amplitudes proportional to the commanded velocities, the swing foot
lifted by bending hip, knee and ankle so that the foot stays parallel to the
ground, arms swinging against the legs. The torso height is fixed, so the
stance leg stays straight. The head is held at zero so that base_link -> laser
stays the fixed offset of the URDF.
"""
import numpy as np

from nao_foql_sim.robot_model import JOINT_INDEX, JOINT_NAMES, joint_limits

STEP_PERIOD_S = 0.5          # one footstep; a gait cycle (left + right) is two
HIP_TO_ANKLE_M = 0.2029      # thigh 0.100 + tibia 0.1029 (URDF)
SWING_LIFT_RAD = 0.45        # hip/knee/ankle bend lifting the swing foot 2 cm (ALMotion StepHeight)
HIP_SWAY_RAD = 0.06          # lateral weight shift onto the stance leg
TURN_YAW_FRACTION = 0.5      # share of a step's turn taken by HipYawPitch
ARM_SWING_GAIN = 1.5        # shoulder pitch per rad of the same-side leg's forward angle
ACTIVITY_RAMP_S = 0.25       # start/stop blend of the animation

_STAND = {
    'LShoulderPitch': 1.45, 'RShoulderPitch': 1.45,
    'LShoulderRoll': 0.15, 'RShoulderRoll': -0.15,
    'LElbowYaw': -1.2, 'RElbowYaw': 1.2,
    'LElbowRoll': -0.45, 'RElbowRoll': 0.45,
    'LHand': 0.3, 'RHand': 0.3,
}


def standing_posture() -> np.ndarray:
    """Joint vector (JOINT_NAMES order) of NAO standing with straight legs and arms down."""
    posture = np.zeros(len(JOINT_NAMES))
    for name, angle in _STAND.items():
        posture[JOINT_INDEX[name]] = angle
    return posture


class GaitAnimator:
    """Joint angles of a walking NAO, advanced in sim time with the walker's velocity."""

    def __init__(self):
        limits = joint_limits()
        self._lower = np.array([limits[name].lower for name in JOINT_NAMES])
        self._upper = np.array([limits[name].upper for name in JOINT_NAMES])
        self._stand = standing_posture()
        self._phase = 0.0
        self._activity = 0.0
        self._velocity = np.zeros(3)

    def advance(self, dt: float, vx: float, vy: float, wz: float) -> None:
        """Move the animation on by dt with the body velocity being walked."""
        moving = bool(vx or vy or wz)
        ramp = dt / ACTIVITY_RAMP_S
        self._activity = min(1.0, self._activity + ramp) if moving else max(0.0, self._activity - ramp)
        if moving:
            self._velocity = np.array([vx, vy, wz], dtype=float)
        if self._activity > 0.0:
            self._phase = (self._phase + np.pi * dt / STEP_PERIOD_S) % (2.0 * np.pi)
        else:
            self._phase = 0.0

    def joint_positions(self) -> np.ndarray:
        """Current joint angles in JOINT_NAMES order, within the URDF limits."""
        q = self._stand.copy()
        if self._activity == 0.0:
            return q
        a = self._activity
        vx, vy, wz = self._velocity
        cos_phase, sin_phase = np.cos(self._phase), np.sin(self._phase)
        stride = a * np.arctan2(vx * STEP_PERIOD_S / 2.0, HIP_TO_ANKLE_M)
        sideways = a * np.arctan2(vy * STEP_PERIOD_S, HIP_TO_ANKLE_M)
        turn = a * TURN_YAW_FRACTION * wz * STEP_PERIOD_S
        sway = a * HIP_SWAY_RAD * sin_phase
        # The left foot swings while sin(phase) > 0, from behind (phase 0) to in front (phase pi).
        forward = {'L': -stride * cos_phase, 'R': stride * cos_phase}
        lift = {'L': a * SWING_LIFT_RAD * max(0.0, sin_phase), 'R': a * SWING_LIFT_RAD * max(0.0, -sin_phase)}
        for side in 'LR':
            # Negative HipPitch moves the leg forward; hip + knee + ankle pitch = 0 keeps the sole flat.
            q[JOINT_INDEX[f'{side}HipPitch']] = -forward[side] - lift[side]
            q[JOINT_INDEX[f'{side}KneePitch']] = 2.0 * lift[side]
            q[JOINT_INDEX[f'{side}AnklePitch']] = forward[side] - lift[side]
            roll = sway - sideways * cos_phase
            q[JOINT_INDEX[f'{side}HipRoll']] = roll
            q[JOINT_INDEX[f'{side}AnkleRoll']] = -roll
            # The arm swings against the leg on its side (larger ShoulderPitch is further back).
            q[JOINT_INDEX[f'{side}ShoulderPitch']] += ARM_SWING_GAIN * forward[side]
        # Both legs open in yaw during each step of a turn (one motor: R mimics L).
        q[JOINT_INDEX['LHipYawPitch']] = -abs(turn) * sin_phase ** 2
        q[JOINT_INDEX['RHipYawPitch']] = q[JOINT_INDEX['LHipYawPitch']]
        return np.clip(q, self._lower, self._upper)
