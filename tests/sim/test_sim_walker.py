"""Walking by velocity: limits, exact integration, the watchdog and the paper's drift statistics."""
import numpy as np
import pytest

from nao_foql_sim.motion_model import REFERENCE_STEP_M
from nao_foql_sim.walker import Walker, WalkLimits, body_increment, rotate, wrap_angle

DT = 0.02


def walk(walker, command, seconds, dt=DT, recommand=True):
    """Advance `walker` for `seconds`, re-sending `command` every step (as a controller would) or only once."""
    states = [walker.ground_truth()]
    for index in range(round(seconds / dt)):
        t = index * dt
        if recommand or index == 0:
            walker.command(*command, t)
        walker.advance(t, dt)
        states.append(walker.ground_truth())
    return states


def noiseless(start=(0.0, 0.0, 0.0)):
    return Walker(start, 0.0, np.random.default_rng(0))


def test_commands_are_clamped_to_nao_limits():
    limits = WalkLimits()
    walker = noiseless()
    walker.command(1.0, -1.0, 5.0, 0.0)
    walker.advance(0.0, DT)
    odometry = walker.odometry()
    assert (odometry.vx, odometry.vy, odometry.wz) == pytest.approx(
        (limits.max_forward, -limits.max_sideways, limits.max_turn))
    walker.command(-1.0, 0.0, -5.0, DT)
    walker.advance(DT, DT)
    assert (walker.odometry().vx, walker.odometry().wz) == pytest.approx((-limits.max_backward, -limits.max_turn))


def test_limits_follow_nao_footsteps():
    limits = WalkLimits()
    # 8 cm forward / 4 cm backward per 0.5 s step, 6 cm and 0.5 rad per two steps.
    assert (limits.max_forward, limits.max_backward, limits.max_sideways, limits.max_turn) == pytest.approx(
        (0.16, 0.08, 0.06, 0.5))


def test_noiseless_walk_follows_the_commanded_arc_exactly():
    walker = noiseless(start=(1.0, 2.0, 0.5))
    walk(walker, (0.1, 0.0, 0.2), 5.0)
    radius, turned = 0.1 / 0.2, 1.0
    local = np.array([radius * np.sin(turned), radius * (1.0 - np.cos(turned))])
    expected = np.array([1.0, 2.0]) + rotate(local, 0.5)
    truth = walker.ground_truth()
    np.testing.assert_allclose([truth.x, truth.y, truth.yaw], [*expected, 0.5 + turned], atol=1e-12)
    odometry = walker.odometry()
    np.testing.assert_allclose([odometry.x, odometry.y, odometry.yaw], [*local, turned], atol=1e-12)


def test_body_increment_is_exact_for_small_and_large_turns():
    for wz in (0.0, 1e-8, 0.3, -2.0):
        coarse = body_increment(np.array([0.1, -0.05, wz]), 1.0)
        fine_pose = np.zeros(3)
        for _ in range(10000):
            step = body_increment(np.array([0.1, -0.05, wz]), 1e-4)
            fine_pose += [*rotate(step[:2], fine_pose[2]), step[2]]
        np.testing.assert_allclose(coarse, fine_pose, atol=1e-7)


def test_watchdog_stops_the_robot_half_a_second_after_the_last_command():
    walker = noiseless()
    states = walk(walker, (0.1, 0.0, 0.0), 2.0, recommand=False)
    assert 0.1 * 0.5 - 1e-9 <= states[-1].x <= 0.1 * (0.5 + DT) + 1e-9
    assert walker.odometry().vx == 0.0
    assert states[-1].x == states[len(states) // 2].x


def test_watchdog_does_not_stop_a_robot_that_keeps_being_commanded():
    walker = noiseless()
    walk(walker, (0.1, 0.0, 0.0), 2.0)
    assert walker.ground_truth().x == pytest.approx(0.2)


def test_odometry_starts_at_zero_and_truth_at_the_start_pose():
    walker = Walker((0.5, -0.2, 3.0), 0.02, np.random.default_rng(1))
    assert tuple(walker.odometry()) == (0.0,) * 6
    assert tuple(walker.ground_truth())[:3] == pytest.approx((0.5, -0.2, 3.0))


def per_step_noise(states, command, dt=DT):
    """n_t of every step, expressed in the robot's true frame at the step's start (isotropic, so still N(0, s^2))."""
    increment = body_increment(np.array(command), dt)
    residuals = []
    for before, after in zip(states[:-1], states[1:]):
        moved = rotate(np.array([after.x - before.x, after.y - before.y]), -before.yaw)
        turned = wrap_angle(after.yaw - before.yaw)
        residuals.append([*(moved - increment[:2]), turned - increment[2]])
    return np.array(residuals), increment


def test_per_step_drift_has_the_configured_statistics():
    q, command = 0.02, (0.12, 0.0, 0.1)
    walker = Walker((0.0, 0.0, 0.0), q, np.random.default_rng(7))
    residuals, increment = per_step_noise(walk(walker, command, 120.0), command)
    travel = np.hypot(*increment[:2]) + 0.1 * abs(increment[2])
    expected_std = q * np.sqrt(travel / REFERENCE_STEP_M)
    count = len(residuals)
    np.testing.assert_allclose(residuals.std(axis=0), expected_std, rtol=0.05)
    assert np.all(np.abs(residuals.mean(axis=0)) < 4.0 * expected_std / np.sqrt(count))


@pytest.mark.parametrize('dt', [0.02, 0.05])
def test_accumulated_heading_drift_depends_on_distance_not_on_the_control_rate(dt):
    q, runs, distance = 0.02, 300, 0.5
    drifts = []
    for seed in range(runs):
        walker = Walker((0.0, 0.0, 0.0), q, np.random.default_rng(seed))
        walk(walker, (0.1, 0.0, 0.0), distance / 0.1, dt=dt)
        drifts.append(walker.ground_truth().yaw - walker.odometry().yaw)
    expected_variance = q ** 2 * distance / REFERENCE_STEP_M
    # Sample variance of 300 normals: relative standard error sqrt(2/299) = 8 %; 0.25 is 3 of them.
    assert np.var(drifts) == pytest.approx(expected_variance, rel=0.25)


def test_same_seed_same_drift_other_seed_other_drift():
    def final(seed):
        walker = Walker((0.0, 0.0, 0.0), 0.02, np.random.default_rng(seed))
        walk(walker, (0.1, 0.02, 0.1), 3.0)
        return tuple(walker.ground_truth())
    assert final(3) == final(3)
    assert final(3) != final(4)


@pytest.mark.parametrize('kwargs, field', [
    ({'motion_noise_q': -0.1}, 'motion_noise_q'),
    ({'command_timeout_s': 0.0}, 'command_timeout_s'),
    ({'start_xy_yaw': (0.0, float('nan'), 0.0)}, 'start_xy_yaw'),
])
def test_bad_walker_arguments_are_rejected_by_name(kwargs, field):
    arguments = {'start_xy_yaw': (0.0, 0.0, 0.0), 'motion_noise_q': 0.02, 'rng': np.random.default_rng(0)}
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=field):
        Walker(**arguments)


def test_bad_commands_and_limits_are_rejected_by_name():
    walker = noiseless()
    with pytest.raises(ValueError, match='vy'):
        walker.command(0.1, float('inf'), 0.0, 0.0)
    with pytest.raises(ValueError, match='dt'):
        walker.advance(0.0, -0.01)
    with pytest.raises(ValueError, match='max_turn'):
        WalkLimits(max_turn=0.0)
