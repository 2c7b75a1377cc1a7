"""Path tracker: path checks, desired trajectory, feed-forward, goal, waiting, drift correction."""
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from nao_fpi_controller.controller import AxisGains
from nao_fpi_controller.limits import NAO_WALK_LIMITS
from nao_fpi_controller.tracker import (MAX_LINE_LENGTH_M, DesiredTrajectory, PathTracker, TrackerConfig,
                                        straight_line_path, validate_path, wrap_angle)

SCRIPT = Path(__file__).resolve().parents[2] / 'scripts' / 'fpi_noise.py'


def load_noise_script():
    spec = importlib.util.spec_from_file_location('fpi_noise', SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def drive(tracker, pose, seconds, rate=10.0):
    """Move a noise-free omni walker with the tracker's commands; return the final pose and the commands."""
    dt = 1.0 / rate
    pose = np.array(pose, dtype=float)
    commands = []
    for step in range(round(seconds * rate) + 1):
        command = tracker.update(pose, step * dt)
        commands.append(command)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose = pose + np.array([(c * command.vx - s * command.vy) * dt, (s * command.vx + c * command.vy) * dt,
                                command.wz * dt])
    return pose, commands


@pytest.mark.parametrize('path, reason', [
    ([], 'empty'), ([[0.0, 0.0]], 'single pose'), ([[0, 0], [np.nan, 0.1]], 'not finite'),
    ([[0, 0, 0, 0], [1, 0, 0, 0]], 'shape'), ([[0.5, 0.5], [0.5, 0.5]], 'zero length')])
def test_bad_paths_are_rejected_with_a_reason(path, reason):
    with pytest.raises(ValueError, match=reason):
        validate_path(path)


def test_decreasing_stamps_are_rejected_equal_ones_accepted():
    path = [[0, 0], [0.1, 0], [0.2, 0]]
    with pytest.raises(ValueError, match='not monotonic'):
        validate_path(path, stamps=[0.0, 2.0, 1.0])
    assert validate_path(path, stamps=[0.0, 0.0, 0.0]).shape == (3, 2)


def test_repeated_points_are_dropped():
    points = validate_path([[0, 0], [0, 0], [0.1, 0], [0.1, 0], [0.2, 0]])
    np.testing.assert_allclose(points, [[0, 0], [0.1, 0], [0.2, 0]])


def test_straight_line_has_exact_ends_and_spacing_at_most_a_tenth():
    line = straight_line_path((0.05, -0.02, 1.0), (1.0, 0.3))
    np.testing.assert_allclose(line[[0, -1]], [[0.05, -0.02], [1.0, 0.3]])
    spacing = np.hypot(*np.diff(line, axis=0).T)
    assert np.all(spacing <= 0.1 + 1e-12) and np.ptp(spacing) < 1e-12
    with pytest.raises(ValueError, match='coincide'):
        straight_line_path((1.0, 1.0), (1.0, 1.0))


def test_trajectory_heading_turns_smoothly_through_a_corner():
    trajectory = DesiredTrajectory([[0, 0], [0.1, 0], [0.1, 0.1]], speed=0.1)
    assert trajectory.pose(0.0)[2] == pytest.approx(0.0)
    assert trajectory.pose(0.1)[2] == pytest.approx(math.pi / 4)
    assert trajectory.pose(0.2)[2] == pytest.approx(math.pi / 2)
    yaws = np.array([trajectory.pose(s)[2] for s in np.linspace(0, 0.2, 201)])
    assert np.max(np.abs(np.diff(yaws))) < 0.01
    np.testing.assert_allclose(trajectory.pose(5.0), [0.1, 0.1, math.pi / 2])


def test_trajectory_keeps_given_yaws():
    trajectory = DesiredTrajectory([[0, 0, 0.0], [1, 0, 1.0]], speed=0.1)
    assert trajectory.pose(0.5)[2] == pytest.approx(0.5)


def test_feedforward_over_a_period_moves_exactly_to_the_next_desired_pose():
    trajectory = DesiredTrajectory([[0, 0], [0.1, 0], [0.2, 0.1], [0.2, 0.2]], speed=0.1)
    for s in (0.0, 0.095, 0.1, 0.23, trajectory.length - 0.005):
        moved = trajectory.pose(s) + trajectory.velocity(s, 0.1) * 0.1
        target = trajectory.pose(s + 0.01)
        np.testing.assert_allclose(moved[:2], target[:2], atol=1e-12)
        assert wrap_angle(moved[2] - target[2]) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(trajectory.velocity(trajectory.length, 0.1), 0.0)


def test_noise_free_walker_follows_the_path_and_stops_at_the_goal():
    path = [[0, 0], [0.1, 0], [0.2, -0.1], [0.3, -0.1], [0.4, 0.0], [0.5, 0.0]]
    tracker = PathTracker()
    tracker.set_path(path, 0.0)
    pose, commands = drive(tracker, (0.0, 0.0, 0.0), seconds=15.0)
    assert max(c.position_error for c in commands) < 1e-9
    reached = [c.goal_reached for c in commands]
    first = reached.index(True)
    assert first * 0.1 == pytest.approx(tracker.trajectory.duration, abs=0.1 + 1e-9)
    assert all(reached[first:])
    assert all(c.velocity.tolist() == [0.0, 0.0, 0.0] for c in commands[first:])
    assert np.hypot(*(pose[:2] - [0.5, 0.0])) < 1e-9


def test_offset_start_converges_within_the_limits():
    tracker = PathTracker()
    tracker.set_path(straight_line_path((0, 0), (1.0, 0)), 0.0)
    pose, commands = drive(tracker, (0.0, 0.12, 0.3), seconds=40.0)
    velocities = np.array([c.velocity for c in commands])
    assert np.all(velocities >= NAO_WALK_LIMITS.lower - 1e-12) and np.all(velocities <= NAO_WALK_LIMITS.upper + 1e-12)
    assert commands[-1].goal_reached
    assert np.hypot(*(pose[:2] - [1.0, 0.0])) <= 0.05


def test_sharp_corner_saturates_the_yaw_rate_and_still_reaches_the_goal():
    tracker = PathTracker()
    tracker.set_path([[0, 0], [0.1, 0], [0.1, 0.1], [0.1, 0.2]], 0.0)
    pose, commands = drive(tracker, (0.0, 0.0, 0.0), seconds=20.0)
    yaw_rates = np.array([c.wz for c in commands])
    assert np.max(np.abs(yaw_rates)) == pytest.approx(NAO_WALK_LIMITS.max_yaw_rate_rps)
    assert commands[-1].goal_reached and np.hypot(*(pose[:2] - [0.1, 0.2])) <= 0.05


def test_desired_pose_waits_for_a_robot_that_does_not_move():
    tracker = PathTracker()
    tracker.set_path(straight_line_path((0, 0), (2.0, 0)), 0.0)
    for step in range(300):
        command = tracker.update((0.0, 0.0, 0.0), step * 0.1)
    lead = tracker.config.max_lead_m + tracker.speed * 0.1
    assert command.desired_pose[0] <= lead + 1e-9
    assert not command.goal_reached


def test_new_path_resets_the_controller():
    path = straight_line_path((0, 0), (1.0, 0))
    tracker = PathTracker()
    tracker.set_path(path, 0.0)
    for step in range(50):
        tracker.update((step * 0.01, 0.05, 0.0), step * 0.1)
    tracker.set_path(path, 5.0)
    fresh = PathTracker()
    fresh.set_path(path, 5.0)
    np.testing.assert_allclose(tracker.update((0, 0.05, 0), 5.0).velocity, fresh.update((0, 0.05, 0), 5.0).velocity)


def test_walking_speed_is_clamped_to_the_nao_limit():
    assert PathTracker(TrackerConfig(walking_speed_mps=0.5)).speed == NAO_WALK_LIMITS.max_forward_mps


def test_bad_updates_are_rejected():
    tracker = PathTracker()
    with pytest.raises(RuntimeError, match='no path'):
        tracker.update((0, 0, 0), 0.0)
    tracker.set_path([[0, 0], [1, 0]], 1.0)
    with pytest.raises(ValueError, match='pose'):
        tracker.update((0, np.nan, 0), 1.0)
    tracker.update((0, 0, 0), 2.0)
    with pytest.raises(ValueError, match='previous update'):
        tracker.update((0, 0, 0), 1.5)


@pytest.mark.parametrize('kwargs, name', [
    ({'rate_hz': 0.0}, 'rate_hz'), ({'goal_tolerance_m': -0.01}, 'goal_tolerance_m'),
    ({'walking_speed_mps': 0.0}, 'walking speed'), ({'memory_s': float('inf')}, 'memory_s')])
def test_bad_config_is_rejected(kwargs, name):
    with pytest.raises(ValueError, match=name):
        TrackerConfig(**kwargs)


def test_pi_alpha_reaches_the_goal_through_eq1_noise_and_beats_no_correction():
    noise = load_noise_script()
    corrected = [noise.simulate(noise.AVOIDANCE_PATH, noise.PAPER_GAINS, 0.02, seed) for seed in range(5)]
    uncorrected = [noise.simulate(noise.AVOIDANCE_PATH, None, 0.02, seed) for seed in range(5)]
    assert all(run['reached_at'] is not None for run in corrected)
    assert all(noise.run_metrics(run)['final_position_error_m'] <= 0.05 for run in corrected)
    rms = [np.mean([noise.run_metrics(run)['rms_position_error_m'] for run in runs])
           for runs in (corrected, uncorrected)]
    assert rms[0] < 0.5 * rms[1]


def test_p_controller_anchor_needs_no_integral():
    tracker = PathTracker(TrackerConfig(gains=(AxisGains(0.9, 0.0, 1.0),) * 3))
    tracker.set_path(straight_line_path((0, 0), (0.5, 0)), 0.0)
    pose, commands = drive(tracker, (0.0, 0.05, 0.0), seconds=20.0)
    assert commands[-1].goal_reached


def test_a_straight_line_longer_than_the_limit_is_refused_not_allocated():
    straight_line_path((0.0, 0.0), (MAX_LINE_LENGTH_M, 0.0))
    with pytest.raises(ValueError, match='refused'):
        straight_line_path((0.0, 0.0), (MAX_LINE_LENGTH_M + 0.01, 0.0))
    with pytest.raises(ValueError, match='refused'):
        straight_line_path((0.0, 0.0), (1e9, 0.0))


def test_reconfigure_keeps_the_path_and_the_progress_along_it():
    tracker = PathTracker()
    tracker.set_path(straight_line_path((0.0, 0.0), (2.0, 0.0)), 0.0)
    pose = np.zeros(3)
    for step in range(1, 11):
        command = tracker.update(pose, step * 0.1)
        pose = pose + 0.1 * command.velocity
    before = tracker.update(pose, 1.1).desired_pose
    tracker.reconfigure(TrackerConfig(walking_speed_mps=0.05))
    after = tracker.update(pose, 1.2).desired_pose
    assert tracker.has_path
    assert after[0] == pytest.approx(before[0] + 0.05 * 0.1, abs=1e-9)  # on from where it was, at the new speed
