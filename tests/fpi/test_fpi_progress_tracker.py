"""The 'progress' reference: the robot's foot on the path, walking forward, sideways and turning at once."""
import math

import numpy as np
import pytest

from nao_fpi_controller.limits import NAO_WALK_LIMITS
from nao_foql_planner.smoothing import polyline_distances
from nao_fpi_controller.tracker import SETTLE_TIMEOUT_S, PathTracker, TrackerConfig

TOP = NAO_WALK_LIMITS.max_forward_mps


def walk(path, pose=None, seconds=60.0, rate=10.0, **config):
    """A noise-free omnidirectional walker, clamped to the NAO's limits, driven by the tracker until the goal:
    (time to the goal or None, true poses (N, 3), commands)."""
    tracker = PathTracker(TrackerConfig(reference='progress', walking_speed_mps=TOP, **config))
    path = np.asarray(path, dtype=float)
    tracker.set_path(path, 0.0)
    if pose is None:
        pose = [*path[0], math.atan2(*(path[1] - path[0])[::-1])]
    pose, dt = np.array(pose, dtype=float), 1.0 / rate
    poses, commands = [pose.copy()], []
    for step in range(round(seconds * rate)):
        command = tracker.update(pose, step * dt)
        if command.goal_reached:
            return step * dt, np.array(poses), commands
        commands.append(command)
        vx, vy, wz = np.clip(command.velocity, NAO_WALK_LIMITS.lower, NAO_WALK_LIMITS.upper)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose = pose + dt * np.array([c * vx - s * vy, s * vx + c * vy, wz])
        poses.append(pose.copy())
    return None, np.array(poses), commands


def speeds(commands):
    return np.array([math.hypot(c.vx, c.vy) for c in commands])


def test_a_straight_line_is_walked_at_top_speed():
    seconds, poses, commands = walk([[0.0, 0.0], [2.0, 0.0]])
    assert seconds is not None and seconds <= 2.0 / TOP + 1.5  # the last centimetres slow down (approach_time_s)
    assert np.all(speeds(commands[:100]) == pytest.approx(TOP))
    assert np.abs(poses[:, 1]).max() < 1e-9


def test_a_right_angle_corner_is_turned_without_stopping():
    path = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
    seconds, poses, commands = walk(path)
    assert seconds is not None and seconds < 2.0 / TOP + 4.0
    before_the_end = speeds(commands)[:-20]
    # Never stops: at the corner it walks sideways at up to 0.06 m/s while it turns.
    assert before_the_end.min() >= NAO_WALK_LIMITS.max_lateral_mps * 0.9
    # It cuts the corner by less than the one-cell direction lookahead, and overshoots outward by little.
    assert polyline_distances(poses[:, :2], path).max() < 0.04


def walked_length(poses):
    return float(np.hypot(*np.diff(poses[:, :2], axis=0).T).sum())


def test_on_a_staircase_the_time_reference_runs_every_cell_and_progress_walks_its_mean_direction():
    cells = [(0.0, 0.0)]
    for _ in range(8):
        x, y = cells[-1]
        cells += [(x + 0.1, y), (x + 0.1, y + 0.1)]
    tracker = PathTracker(TrackerConfig(reference='time', walking_speed_mps=TOP))
    tracker.set_path(cells, 0.0)
    pose, poses = np.zeros(3), [np.zeros(3)]
    for step in range(400):
        command = tracker.update(pose, step * 0.1)
        if command.goal_reached:
            time_reference_s = step * 0.1
            break
        vx, vy, wz = np.clip(command.velocity, NAO_WALK_LIMITS.lower, NAO_WALK_LIMITS.upper)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose = pose + 0.1 * np.array([c * vx - s * vy, s * vx + c * vy, wz])
        poses.append(pose)
    progress_s, progress_poses, _ = walk(cells, pose=[0.0, 0.0, math.pi / 4])
    # x_D runs the 1.6 m of cell edges at the walking speed (10 s); the robot's foot on the path moves as fast
    # as the robot walks near the 1.13 m diagonal.
    assert time_reference_s >= 1.6 / TOP
    assert progress_s <= 0.85 * time_reference_s
    assert walked_length(progress_poses) < 1.15 < walked_length(np.array(poses))


def test_a_staircase_is_walked_along_its_mean_direction_without_stopping_at_cells():
    cells = [(0.0, 0.0)]
    for _ in range(8):
        x, y = cells[-1]
        cells += [(x + 0.1, y), (x + 0.1, y + 0.1)]
    seconds, poses, commands = walk(cells, pose=[0.0, 0.0, math.pi / 4])
    assert seconds is not None
    assert speeds(commands)[:-15].min() > 0.08   # no stop at any cell
    away = np.hypot(*(poses[:, :2] - cells[-1]).T) > 0.2         # before the last cell, where it settles
    assert np.abs(poses[10:][away[10:], 2] - math.pi / 4).max() < 0.35  # the heading: near the stairs' direction
    assert seconds < 1.6 * 8 * 0.2 / TOP


def test_a_robot_beside_the_path_comes_back_with_its_forward_axis():
    seconds, poses, commands = walk([[0.0, 0.0], [3.0, 0.0]], pose=[0.0, 0.1, 0.0])
    # Back within 1 cm in 2 s: the sideways axis alone (PI^alpha on 0.1 m, saturated at 0.06 m/s) needs 2.7 s.
    back = np.flatnonzero(np.abs(poses[:, 1]) < 0.01)
    assert back.size and back[0] * 0.1 <= 2.0
    assert np.abs(poses[back[0]:, 1]).max() < 0.01


def test_walking_sideways_the_speed_is_the_lateral_limit():
    # The robot faces +y and the path runs along +x: only the sideways axis moves it along the path at first.
    seconds, poses, commands = walk([[0.0, 0.0], [2.0, 0.0]], pose=[0.0, 0.0, math.pi / 2])
    first = commands[0]
    assert abs(first.vx) < 0.02 and first.vy == pytest.approx(-NAO_WALK_LIMITS.max_lateral_mps, abs=0.01)
    assert first.wz == pytest.approx(-NAO_WALK_LIMITS.max_yaw_rate_rps)
    assert seconds is not None


def test_with_the_way_on_behind_it_the_robot_turns_on_the_spot_instead_of_walking_backward_blind():
    tracker = PathTracker(TrackerConfig(reference='progress', walking_speed_mps=TOP))
    tracker.set_path([[0.0, 0.0], [2.0, 0.0]], 0.0)
    behind = tracker.update([0.0, 0.0, math.pi / 2 + 0.01], 0.0)   # just over 90 degrees: turn only
    assert behind.vx == 0.0 and abs(behind.vy) < 1e-9 and behind.wz == pytest.approx(-NAO_WALK_LIMITS.max_yaw_rate_rps)
    seconds, poses, _ = walk([[0.0, 0.0], [2.0, 0.0]], pose=[0.0, 0.0, math.pi])
    assert seconds is not None and poses[:, 0].min() >= -1e-9      # never a step backward, away from the goal


def test_at_45_degrees_off_the_path_the_speed_fits_both_axes_and_keeps_the_direction():
    tracker = PathTracker(TrackerConfig(reference='progress', walking_speed_mps=TOP))
    tracker.set_path([[0.0, 0.0], [2.0, 0.0]], 0.0)
    first = tracker.update([0.0, 0.0, math.pi / 4], 0.0)
    # Along the path is -45 degrees in base_link; 0.06 m/s sideways allows 0.085 m/s in all, not 0.16 clipped
    # to (0.113, -0.06), which would walk 28 degrees off the path.
    assert math.atan2(first.vy, first.vx) == pytest.approx(-math.pi / 4, abs=0.03)
    assert math.hypot(first.vx, first.vy) == pytest.approx(NAO_WALK_LIMITS.max_lateral_mps * math.sqrt(2), rel=0.03)


def test_the_foot_does_not_jump_to_the_other_leg_of_a_hairpin():
    # Out 1.5 m and back 0.3 m to the side; the robot starts nearer the return leg than its own.
    path = np.array([[0.0, 0.0], [1.5, 0.0], [1.5, 0.3], [0.0, 0.3]])
    seconds, poses, commands = walk(path, pose=[0.2, 0.2, 0.0])
    assert seconds is not None
    assert poses[:, 0].max() > 1.4  # it went round the hairpin instead of cutting across at the start
    assert np.hypot(*(poses[-1, :2] - path[-1])) <= TrackerConfig().goal_tolerance_m


def test_the_goal_is_reached_within_the_tolerance_once_settled_and_latched():
    tracker = PathTracker(TrackerConfig(reference='progress', walking_speed_mps=TOP))
    tracker.set_path([[0.0, 0.0], [1.0, 0.0]], 0.0)
    assert not tracker.update([0.94, 0.0, 0.0], 0.1).goal_reached   # 0.06 m away: outside the 0.05 m tolerance
    inside = tracker.update([0.951, 0.0, 0.0], 0.2)                  # inside, but still walking at 0.044 m/s
    assert not inside.goal_reached and inside.vx > 0.02
    settled = tracker.update([0.985, 0.0, 0.0], 0.3)                 # 1.5 cm: the command is down to 0.014 m/s
    assert settled.goal_reached and settled.velocity.tolist() == [0.0, 0.0, 0.0]
    assert tracker.update([0.5, 0.0, 0.0], 0.4).goal_reached         # latched until the next path


def test_a_robot_inside_the_tolerance_that_does_not_settle_arrives_after_the_settle_timeout():
    tracker = PathTracker(TrackerConfig(reference='progress', walking_speed_mps=TOP))
    tracker.set_path([[0.0, 0.0], [1.0, 0.0]], 0.0)
    t = 0.1
    while t < 0.1 + SETTLE_TIMEOUT_S - 1e-9:                         # blocked 4 cm short, commanded 0.036 m/s
        assert not tracker.update([0.96, 0.0, 0.0], t).goal_reached
        t += 0.1
    assert tracker.update([0.96, 0.0, 0.0], t + 0.1).goal_reached


def test_on_walked_missions_the_robot_stops_nearer_the_goal_than_the_tolerance_edge():
    seconds, poses, _ = walk([[0.0, 0.0], [1.0, 0.3], [2.0, 0.0]])
    assert seconds is not None and np.hypot(*(poses[-1, :2] - [2.0, 0.0])) < 0.025


@pytest.mark.parametrize('name, value', [('reference', 'carrot'), ('heading_lookahead_m', 0.0),
                                         ('approach_time_s', math.nan)])
def test_bad_progress_settings_are_refused(name, value):
    with pytest.raises(ValueError, match=name):
        TrackerConfig(**{name: value})


def test_the_smoothed_paper_path_is_walked_at_near_top_speed_and_keeps_its_clearance():
    """The planner's smoothed avoidance path of the paper board (4 segments, rounded corners, 1.7 m):
    walked in at most 1.15 x its length at top speed (plus the approach), never nearer an obstacle point than
    1 cm inside the safe distance."""
    import importlib.util
    from pathlib import Path
    from nao_foql_planner.planning import plan
    from nao_foql_planner.smoothing import smooth_path
    from nao_foql_sim.scenario import load_scenario
    script = Path(__file__).resolve().parents[2] / 'scripts' / 'compare_learners.py'
    spec = importlib.util.spec_from_file_location('compare_learners', script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    points, robot, goal, _ = module.avoidance_problem(load_scenario('paper_two_obstacles'))
    result = plan(points, robot, goal, 'astar')
    safe = result.board.config.safe_distance_m
    smoothed = smooth_path(result.path_xy, result.board.obstacle_points, safe)
    seconds, poses, commands = walk(smoothed.path, pose=[*robot, 0.0])
    assert seconds is not None and seconds <= 1.15 * smoothed.length_m / TOP + 1.5
    assert speeds(commands)[:-15].min() > 0.05
    nearest = np.min(np.hypot(*(poses[:, None, :2] - result.board.obstacle_points[None]).transpose(2, 0, 1)), axis=1)
    assert nearest.min() > safe - 0.01
