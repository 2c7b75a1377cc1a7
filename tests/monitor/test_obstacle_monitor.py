"""The obstacle monitor (trigger, hysteresis, path validation) on its local map, at its exact thresholds."""
import math

import numpy as np
import pytest

from nao_foql_planner.local_map import LocalMap
from nao_foql_planner.obstacle_monitor import (AWAITING_PLAN, FOLLOWING, HOLDING, WALKING, MonitorConfig,
                                               ObstacleMonitor, base_to_map, scan_points_in_base)

ANGLE_MIN = -math.radians(120)
INCREMENT = math.radians(0.36)
BEAMS = 667
CONFIG = MonitorConfig()


def scan_of_poles(poles, pose=(0.0, 0.0, 0.0)):
    """Ranges of a 240 degree scan from the laser at pose (map frame) seeing poles (x, y, radius) in map."""
    angles = pose[2] + ANGLE_MIN + INCREMENT * np.arange(BEAMS)
    ranges = np.full(BEAMS, np.inf)
    d = np.column_stack([np.cos(angles), np.sin(angles)])
    for x, y, radius in poles:
        cx, cy = x - pose[0], y - pose[1]
        b = d @ [cx, cy]
        disc = b ** 2 - (cx ** 2 + cy ** 2 - radius ** 2)
        hit = (disc >= 0) & (b > 0)
        ranges[hit] = np.minimum(ranges[hit], b[hit] - np.sqrt(disc[hit]))
    return ranges


class Robot:
    """A monitor with its map, fed scans of poles as the node does (map first, then the decision)."""

    def __init__(self, config=CONFIG):
        self.map = LocalMap()
        self.monitor = ObstacleMonitor(self.map, config)
        self.t = 0.0

    def scan(self, poles, pose, goal=(3.0, 0.0)):
        self.t += 0.1
        ranges = scan_of_poles(poles, pose)
        self.map.update(ranges, ANGLE_MIN, INCREMENT, 0.02, 5.6, pose)
        points = scan_points_in_base(ranges, ANGLE_MIN, INCREMENT, 0.02, 5.6, self.monitor.config)
        return self.monitor.update(points, pose, goal, self.t)

    def returns(self, points_base, pose=(0.0, 0.0, 0.0), goal=(3.0, 0.0), t=None):
        """The decision for exact returns (base_link), without a scan: thresholds to the last bit."""
        self.t = self.t + 0.1 if t is None else t
        return self.monitor.update(np.asarray(points_base, dtype=float), pose, goal, self.t)


def test_invalid_returns_are_dropped():
    ranges = np.array([1.0, np.inf, np.nan, 0.01, 6.0, 2.0, -np.inf])
    result = scan_points_in_base(ranges, 0.0, math.pi / 2, 0.02, 5.6, CONFIG)
    np.testing.assert_allclose(result, [[1.0, 0.0], [0.0, 2.0]], atol=1e-12)


def test_laser_offset_is_applied():
    config = MonitorConfig(laser_x=0.05, laser_yaw=math.pi / 2)
    np.testing.assert_allclose(scan_points_in_base([1.0], 0.0, 0.1, 0.02, 5.6, config), [[0.05, 1.0]], atol=1e-12)
    np.testing.assert_allclose(config.laser_pose((1.0, 2.0, math.pi / 2)), (1.0, 2.05, math.pi), atol=1e-12)


def test_base_to_map_rotates_and_translates():
    np.testing.assert_allclose(base_to_map([[1.0, 0.0]], (1.0, 2.0, math.pi / 2)), [[1.0, 3.0]], atol=1e-12)


def test_the_trigger_distance_is_inclusive_to_the_last_bit():
    assert Robot().returns([[0.35, 0.0]] * 3) is not None
    assert Robot().returns([[math.nextafter(0.35, 1.0), 0.0]] * 3) is None


def test_min_beams_returns_are_needed():
    assert Robot().returns([[0.35, 0.0]] * 2) is None
    assert Robot().returns([[0.35, 0.0]] * 2 + [[0.2, 0.1]]) is not None


def test_triggers_at_the_trigger_distance_not_before():
    robot = Robot()
    assert robot.scan([(0.50, 0.0, 0.05)], (0.0, 0.0, 0.0)) is None      # surface at 0.45 m
    alert = robot.scan([(0.50, 0.0, 0.05)], (0.11, 0.0, 0.0))           # surface at 0.34 m
    assert alert is not None
    assert alert.d_ro == pytest.approx(0.34, abs=1e-3)
    assert alert.beams_in_range >= 3 and 'returns ahead' in alert.reason
    assert np.all(np.hypot(*(alert.obstacle_points - [0.11, 0.0]).T) <= 1.5)


def test_obstacles_behind_do_not_trigger():
    robot = Robot()
    assert robot.scan([(-0.3, 0.0, 0.05)], (0.0, 0.0, math.pi)) is None  # in sight, but away from the goal


def test_ahead_means_toward_the_goal():
    pose = (1.5, 0.0, -math.pi / 2)  # facing -y at the end of a path stepping back to the course
    pole = [(1.5, -0.39, 0.05)]      # straight ahead of the heading, beside the way to the goal at +x
    assert Robot().scan(pole, pose, goal=(2.5, 0.5)) is None
    assert Robot().scan(pole, pose, goal=(1.5, -3.0)) is not None


def test_alert_points_come_from_the_map_with_far_sides_seen_before():
    robot = Robot()
    robot.scan([(1.0, 0.0, 0.1)], (1.0, -1.0, math.pi / 2))   # the pole's south side, seen from the side
    robot.scan([(1.0, 0.0, 0.1)], (2.0, 0.0, math.pi))        # its east side, seen from beyond
    alert = robot.scan([(1.0, 0.0, 0.1)], (0.56, 0.0, 0.0))   # west side at 0.34 m: triggers
    assert alert is not None
    east = alert.obstacle_points[:, 0] > 1.05
    assert np.any(east), 'the far side seen earlier is in the alert'
    np.testing.assert_allclose(np.hypot(*(alert.obstacle_points - [1.0, 0.0]).T), 0.1, atol=2e-3)


def test_after_an_alert_nothing_triggers_until_the_plan_or_the_timeout():
    robot = Robot()
    assert robot.returns([[0.3, 0.0]] * 3, t=5.0) is not None
    assert robot.monitor.state == AWAITING_PLAN
    assert robot.returns([[0.2, 0.0]] * 3, t=5.1) is None
    assert robot.returns([[0.2, 0.0]] * 3, t=5.0 + CONFIG.plan_timeout_s) is None
    assert robot.returns([[0.2, 0.0]] * 3, t=5.0 + CONFIG.plan_timeout_s + 1e-6) is not None  # no answer: again


def test_following_the_path_the_known_obstacle_does_not_retrigger():
    robot = Robot()
    assert robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0)) is not None
    robot.monitor.path_received([(0.1 * k, 0.4) for k in range(15)])
    assert robot.monitor.state == FOLLOWING
    # Walking along the edge: the same pole even closer than the safe distance.
    assert robot.scan([(0.5, 0.0, 0.05)], (0.3, 0.15, 0.0)) is None


def test_following_the_path_a_new_obstacle_inside_the_safe_distance_retriggers():
    robot = Robot()
    robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0))
    robot.monitor.path_received([(0.1 * k, 0.4) for k in range(15)])
    assert robot.returns([[0.3, 0.0]] * 3, pose=(0.5, 0.4, 0.0)) is not None   # new, at exactly the safe distance
    robot.monitor.path_received([(0.5 + 0.1 * k, 0.4) for k in range(15)])
    assert robot.returns([[math.nextafter(0.3, 1.0), 0.0]] * 3, pose=(0.5, 0.4, 0.0)) is None


def test_after_the_path_a_known_obstacle_triggers_only_inside_the_safe_distance():
    robot = Robot()
    robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0))
    robot.monitor.path_received([(0.1, 0.0), (0.1, 0.1)])
    assert robot.monitor.pose_update((0.1, 0.1)) and robot.monitor.state == WALKING
    assert robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0)) is None            # 0.34 m, known
    # Returns on the known pole's surface (0.45, 0) from x = 0.15: exactly the safe distance, then just beyond.
    assert robot.returns([[math.nextafter(0.3, 1.0), 0.0]] * 3, pose=(0.15, 0.0, 0.0)) is None
    assert robot.returns([[0.3, 0.0]] * 3, pose=(0.15, 0.0, 0.0)) is not None


def test_a_new_goal_forgets_what_was_known_and_the_path():
    robot = Robot()
    robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0))
    robot.monitor.path_received([(0.1 * k, 0.4) for k in range(15)])
    robot.monitor.new_goal()
    assert robot.monitor.state == WALKING
    assert robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0)) is not None        # 0.34 m triggers again


def test_an_empty_path_means_walking_with_nothing_suppressed():
    robot = Robot()
    robot.returns([[0.3, 0.0]] * 3)
    robot.monitor.path_received([])
    assert robot.monitor.state == WALKING
    assert robot.returns([[0.34, 0.0]] * 3) is not None    # 0.34 m triggers: the threshold is 0.35 m again


def test_holding_nothing_triggers_until_a_new_goal():
    robot = Robot()
    robot.monitor.hold()
    assert robot.returns([[0.1, 0.0]] * 5) is None
    robot.monitor.path_received([(0.0, 0.0), (0.1, 0.0)])
    assert robot.monitor.state == HOLDING
    robot.monitor.new_goal()
    assert robot.returns([[0.1, 0.0]] * 5) is not None


def test_map_points_close_to_the_rest_of_the_path_ask_for_a_new_plan():
    robot = Robot()
    robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0))
    path = [(0.1, 0.1 * k) for k in range(5)] + [(0.1 * k, 0.4) for k in range(1, 15)] + [(1.4, 0.3), (1.4, 0.2)]
    robot.monitor.path_received(path)
    pose = (0.8, 0.4, 0.0)
    assert robot.scan([(1.4, -0.15, 0.05)], pose) is None  # surface 0.30 m from the last waypoint
    alert = robot.scan([(1.4, -0.05, 0.05)], pose)         # surface 0.20 m from it: the path is unsafe
    assert alert is not None and 'rest of the path' in alert.reason
    assert np.min(np.hypot(*(alert.obstacle_points - [0.45, 0.0]).T)) < 0.02  # the first pole is in it too


def test_the_path_already_walked_is_not_validated():
    robot = Robot()
    robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0))
    robot.monitor.path_received([(0.1, 0.1 * k) for k in range(5)] + [(0.1 * k, 0.4) for k in range(1, 15)])
    # A pole next to the start of the path, behind the robot (seen by a laser turned back to it).
    robot.scan([(0.1, 0.15, 0.05)], (1.0, 0.4, math.pi))
    assert robot.scan([], (1.0, 0.4, 0.0)) is None


@pytest.mark.parametrize('field, value', [
    ('trigger_distance', -0.1), ('trigger_distance', math.nan), ('min_beams', 0), ('min_beams', True),
    ('sector_half_angle', 0.0), ('perception_radius', 0.1), ('safe_distance', 0.5), ('plan_timeout_s', 0.0)])
def test_bad_configuration_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        MonitorConfig(**{field: value})


def test_non_finite_pose_is_rejected():
    with pytest.raises(ValueError, match='pose'):
        Robot().returns(np.zeros((0, 2)), pose=(math.nan, 0.0, 0.0))
