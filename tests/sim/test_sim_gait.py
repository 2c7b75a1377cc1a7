"""The gait animation: standing when idle, alternating steps when walking, always within joint limits."""
import numpy as np
from hypothesis import given, settings, strategies as st

from nao_foql_sim.gait import STEP_PERIOD_S, GaitAnimator, standing_posture
from nao_foql_sim.robot_model import JOINT_INDEX, JOINT_NAMES, joint_limits
from nao_foql_sim.walker import WalkLimits

DT = 0.02


def frames(animator, velocity, seconds):
    result = []
    for _ in range(round(seconds / DT)):
        animator.advance(DT, *velocity)
        result.append(animator.joint_positions())
    return np.array(result)


def column(trajectory, name):
    return trajectory[:, JOINT_INDEX[name]]


def test_idle_robot_stands_still():
    animator = GaitAnimator()
    trajectory = frames(animator, (0.0, 0.0, 0.0), 1.0)
    np.testing.assert_array_equal(trajectory, np.tile(standing_posture(), (len(trajectory), 1)))


def test_walking_alternates_the_swing_leg_once_per_step():
    trajectory = frames(GaitAnimator(), (0.1, 0.0, 0.0), 4.0)[round(1.0 / DT):]
    left_lift, right_lift = column(trajectory, 'LKneePitch'), column(trajectory, 'RKneePitch')
    assert left_lift.max() > 0.5 and right_lift.max() > 0.5
    assert np.all(np.minimum(left_lift, right_lift) < 1e-9), 'one foot is always on the ground'
    # Lift-offs of the left foot come once per gait cycle (two steps).
    lifting = np.flatnonzero((left_lift[1:] > 0.0) & (left_lift[:-1] == 0.0))
    np.testing.assert_allclose(np.diff(lifting) * DT, 2 * STEP_PERIOD_S, atol=DT)


def test_soles_stay_parallel_to_the_floor_and_hip_yaw_pitch_is_one_motor():
    trajectory = frames(GaitAnimator(), (0.12, 0.03, 0.3), 3.0)
    for side in 'LR':
        pitch_sum = sum(column(trajectory, f'{side}{joint}Pitch') for joint in ('Hip', 'Knee', 'Ankle'))
        np.testing.assert_allclose(pitch_sum, 0.0, atol=1e-12)
        np.testing.assert_allclose(column(trajectory, f'{side}HipRoll'), -column(trajectory, f'{side}AnkleRoll'))
    np.testing.assert_array_equal(column(trajectory, 'LHipYawPitch'), column(trajectory, 'RHipYawPitch'))


def test_arms_swing_against_the_legs():
    trajectory = frames(GaitAnimator(), (0.1, 0.0, 0.0), 3.0)[round(1.0 / DT):]
    left_leg_forward = -column(trajectory, 'LHipPitch') - column(trajectory, 'LKneePitch') / 2
    left_arm_back = column(trajectory, 'LShoulderPitch')
    assert np.corrcoef(left_leg_forward, left_arm_back)[0, 1] > 0.9


def test_head_stays_still_so_the_laser_offset_is_fixed():
    trajectory = frames(GaitAnimator(), (0.16, 0.06, 0.5), 2.0)
    assert np.all(column(trajectory, 'HeadYaw') == 0.0) and np.all(column(trajectory, 'HeadPitch') == 0.0)


def test_robot_settles_back_to_standing_after_stopping():
    animator = GaitAnimator()
    frames(animator, (0.1, 0.0, 0.0), 1.3)
    trajectory = frames(animator, (0.0, 0.0, 0.0), 1.0)
    np.testing.assert_array_equal(trajectory[-1], standing_posture())


WALK = WalkLimits()


@settings(max_examples=40, deadline=None)
@given(st.floats(-WALK.max_backward, WALK.max_forward), st.floats(-WALK.max_sideways, WALK.max_sideways),
       st.floats(-WALK.max_turn, WALK.max_turn), st.floats(DT, 2.0))
def test_any_walkable_command_animates_within_the_urdf_limits_without_clipping(vx, vy, wz, seconds):
    limits = joint_limits()
    lower = np.array([limits[name].lower for name in JOINT_NAMES])
    upper = np.array([limits[name].upper for name in JOINT_NAMES])
    trajectory = frames(GaitAnimator(), (vx, vy, wz), seconds)
    assert np.all(trajectory >= lower) and np.all(trajectory <= upper)
    # Had a limit clipped a leg joint, the sole would no longer be parallel to the floor.
    for side in 'LR':
        pitch_sum = sum(column(trajectory, f'{side}{joint}Pitch') for joint in ('Hip', 'Knee', 'Ankle'))
        np.testing.assert_allclose(pitch_sum, 0.0, atol=1e-12)
