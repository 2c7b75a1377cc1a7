import math

import numpy as np
import pytest

from nao_foql_planner.obstacle_monitor import MonitorConfig, ObstacleMonitor, base_to_map, scan_points_in_base

ANGLE_MIN = -math.radians(120)
INCREMENT = math.radians(0.36)
BEAMS = 667


def scan_of_pole(distance, bearing, radius=0.05, noise=0.0, seed=0):
    """Ranges of a 240 degree scan that sees one pole of radius at (distance, bearing) from the laser."""
    rng = np.random.default_rng(seed)
    angles = ANGLE_MIN + INCREMENT * np.arange(BEAMS)
    ranges = np.full(BEAMS, np.inf)
    cx, cy = distance * math.cos(bearing), distance * math.sin(bearing)
    d = np.column_stack([np.cos(angles), np.sin(angles)])
    b = d @ [cx, cy]
    disc = b ** 2 - (cx ** 2 + cy ** 2 - radius ** 2)
    hit = (disc >= 0) & (b > 0)
    ranges[hit] = b[hit] - np.sqrt(disc[hit]) + noise * rng.normal(size=hit.sum())
    return ranges


def points(ranges, config=MonitorConfig()):
    return scan_points_in_base(ranges, ANGLE_MIN, INCREMENT, 0.02, 5.6, config)


def test_invalid_returns_are_dropped():
    ranges = np.array([1.0, np.inf, np.nan, 0.01, 6.0, 2.0])
    result = scan_points_in_base(ranges, 0.0, math.pi / 2, 0.02, 5.6, MonitorConfig())
    np.testing.assert_allclose(result, [[1.0, 0.0], [0.0, 2.0]], atol=1e-12)


def test_laser_offset_is_applied():
    config = MonitorConfig(laser_x=0.05, laser_yaw=math.pi / 2)
    result = scan_points_in_base([1.0], 0.0, 0.1, 0.02, 5.6, config)
    np.testing.assert_allclose(result, [[0.05, 1.0]], atol=1e-12)


def test_base_to_map_rotates_and_translates():
    np.testing.assert_allclose(base_to_map([[1.0, 0.0]], (1.0, 2.0, math.pi / 2)), [[1.0, 3.0]], atol=1e-12)


def test_triggers_at_the_trigger_distance_not_before():
    monitor = ObstacleMonitor()
    assert monitor.update(points(scan_of_pole(0.45, 0.0)), (0.0, 0.0, 0.0)) is None  # surface at 0.40 m
    alert = monitor.update(points(scan_of_pole(0.39, 0.0)), (0.0, 0.0, 0.0))           # surface at 0.34 m
    assert alert is not None
    assert alert.d_ro == pytest.approx(0.34, abs=1e-3)
    assert alert.beams_in_range >= 3
    assert np.all(np.hypot(*alert.obstacle_points.T) <= 1.5)


def test_a_single_noisy_beam_does_not_trigger():
    ranges = np.full(BEAMS, np.inf)
    ranges[BEAMS // 2] = 0.2
    assert ObstacleMonitor().update(points(ranges), (0.0, 0.0, 0.0)) is None


def test_obstacles_behind_do_not_trigger():
    assert ObstacleMonitor().update(points(scan_of_pole(0.3, math.radians(110))), (0.0, 0.0, 0.0)) is None


def test_obstacle_points_are_in_the_map_frame():
    alert = ObstacleMonitor().update(points(scan_of_pole(0.38, 0.0)), (1.0, 1.0, math.pi / 2))
    nearest = alert.obstacle_points[np.argmin(np.hypot(*(alert.obstacle_points - [1.0, 1.0]).T))]
    np.testing.assert_allclose(nearest, [1.0, 1.33], atol=5e-3)


def test_hysteresis_same_obstacle_does_not_retrigger_while_avoiding():
    monitor = ObstacleMonitor()
    assert monitor.update(points(scan_of_pole(0.39, 0.0)), (0.0, 0.0, 0.0)) is not None
    assert monitor.avoiding
    # Walking along the edge: the same pole even closer than the safe distance.
    assert monitor.update(points(scan_of_pole(0.32, 0.3)), (0.02, 0.0, 0.0)) is None


def test_a_new_obstacle_closer_than_safe_distance_retriggers_while_avoiding():
    monitor = ObstacleMonitor()
    monitor.update(points(scan_of_pole(0.39, 0.0)), (0.0, 0.0, 0.0))
    # A different pole 0.5 m to the left, its surface 0.28 m away.
    second = points(scan_of_pole(0.33, 0.0))
    assert monitor.update(second, (0.0, 0.5, 0.0)) is not None


def test_after_avoiding_the_monitor_triggers_again():
    monitor = ObstacleMonitor()
    monitor.update(points(scan_of_pole(0.39, 0.0)), (0.0, 0.0, 0.0))
    monitor.finish_avoiding()
    assert monitor.update(points(scan_of_pole(0.39, 0.0)), (3.0, 0.0, 0.0)) is not None


@pytest.mark.parametrize('field, value', [
    ('trigger_distance', -0.1), ('trigger_distance', math.nan), ('min_beams', 0),
    ('sector_half_angle', 0.0), ('perception_radius', 0.1), ('safe_distance', 0.5)])
def test_bad_configuration_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        MonitorConfig(**{field: value})


def test_non_finite_pose_is_rejected():
    with pytest.raises(ValueError, match='pose'):
        ObstacleMonitor().update(np.zeros((0, 2)), (math.nan, 0.0, 0.0))


def test_after_avoiding_a_known_obstacle_triggers_only_inside_the_safe_distance():
    monitor = ObstacleMonitor()
    monitor.update(points(scan_of_pole(0.39, 0.0)), (0.0, 0.0, 0.0))
    monitor.finish_avoiding()
    assert monitor.update(points(scan_of_pole(0.39, 0.0)), (0.0, 0.0, 0.0)) is None  # 0.34 m, known
    assert monitor.update(points(scan_of_pole(0.32, 0.0)), (0.07, 0.0, 0.0)) is not None  # 0.27 m: danger


def test_ahead_means_toward_the_goal_when_it_is_known():
    # Facing -y (as at the end of a path stepping back to the course), the pole is straight ahead of the
    # heading but behind the robot on the way to a goal at +x.
    pole = points(scan_of_pole(0.38, 0.0))
    pose = (1.5, 0.0, -math.pi / 2)
    assert ObstacleMonitor().update(pole, pose) is not None
    assert ObstacleMonitor().update(pole, pose, goal_xy=(2.5, 0.5)) is None


def test_returns_seen_close_to_the_rest_of_the_path_ask_for_a_new_plan():
    monitor = ObstacleMonitor()
    monitor.update(points(scan_of_pole(0.39, 0.0)), (0.0, 0.0, 0.0))
    path = [(0.0, 0.1 * k) for k in range(5)] + [(0.1 * k, 0.4) for k in range(1, 15)] + [(1.4, 0.3), (1.4, 0.2)]
    monitor.start_avoiding(path)
    robot = (0.8, 0.4, 0.0)

    def pole_at(x, y):
        return points(scan_of_pole(math.hypot(x - robot[0], y - robot[1]), math.atan2(y - robot[1], x - robot[0])))

    assert monitor.update(pole_at(1.4, -0.15), robot) is None  # surface 0.30 m from the last waypoint
    alert = monitor.update(pole_at(1.4, -0.05), robot)         # surface 0.20 m from it: the path is unsafe
    assert alert is not None
    # The new plan gets every point known so far (the first pole too), not only this scan's.
    assert np.min(np.hypot(*(alert.obstacle_points - [0.34, 0.0]).T)) < 0.02


def test_the_path_already_walked_is_not_validated():
    monitor = ObstacleMonitor()
    monitor.update(points(scan_of_pole(0.39, 0.0)), (0.0, 0.0, 0.0))
    monitor.start_avoiding([(0.0, 0.1 * k) for k in range(5)] + [(0.1 * k, 0.4) for k in range(1, 15)])
    behind = points(scan_of_pole(0.3, math.radians(200 - 360)))  # near the start of the path, behind the robot
    assert monitor.update(behind, (1.0, 0.4, 0.0)) is None
