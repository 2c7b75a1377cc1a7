"""The obstacle monitor (trigger, hysteresis, path validation) on its local map, at its exact thresholds."""
import math

import numpy as np
import pytest

from nao_foql_planner.local_map import LocalMap
from nao_foql_planner.obstacle_monitor import AWAITING_PLAN, FOLLOWING, HOLDING, WALKING, MonitorConfig, ObstacleMonitor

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


class ExactMap:
    """The part of LocalMap the monitor uses, holding given points exactly: thresholds to the last bit."""

    def __init__(self):
        self.points = np.empty((0, 2))
        self.reported = np.zeros(0, dtype=bool)
        self.moving = np.zeros(0, dtype=bool)
        self.latest_usable_fraction = 1.0   # of the latest scan's beams, a return or free
        self.latest_footprint_ranges = np.empty(0)   # the latest scan's returns inside the robot's footprint

    def add(self, points, moving=False):
        self.points = np.vstack([self.points, np.asarray(points, dtype=float).reshape(-1, 2)])
        self.reported = np.append(self.reported, np.zeros(len(points), dtype=bool))
        self.moving = np.append(self.moving, np.full(len(points), moving))

    def moved_in_points(self, centre_xy, radius_m, within_scans, apart_m):
        return self.points[self._within(centre_xy, radius_m) & self.moving]

    def hit_by_latest_scan(self, points_xy):
        return np.ones(len(points_xy), dtype=bool)   # what it holds is what is seen now

    def _within(self, centre, radius):
        return np.hypot(*(self.points - np.asarray(centre)).T) <= radius

    def occupied_points(self, centre_xy, radius_m):
        return self.points[self._within(centre_xy, radius_m)]

    def mark_reported(self, centre_xy, radius_m):
        self.reported |= self._within(centre_xy, radius_m)

    def clear_reported(self):
        self.reported[:] = False

    def is_reported(self, points_xy, radius_m):
        known = self.points[self.reported]
        return np.array([bool(len(known)) and np.hypot(*(known - p).T).min() <= radius_m for p in points_xy],
                        dtype=bool)


class Robot:
    """A monitor with its map, fed scans of poles as the node does (map first, then the decision)."""

    def __init__(self, config=CONFIG, local_map=None):
        self.map = LocalMap() if local_map is None else local_map
        self.monitor = ObstacleMonitor(self.map, config)
        self.t = 0.0

    def scan(self, poles, pose, goal=(3.0, 0.0)):
        self.t += 0.1
        self.map.update(scan_of_poles(poles, pose), ANGLE_MIN, INCREMENT, 0.02, 5.6, pose)
        return self.monitor.update(pose, goal, self.t)

    def decide(self, pose=(0.0, 0.0, 0.0), goal=(3.0, 0.0), t=None):
        self.t = self.t + 0.1 if t is None else t
        return self.monitor.update(pose, goal, self.t)


def exact(points):
    """A Robot on an ExactMap holding points (map frame)."""
    local_map = ExactMap()
    local_map.add(points)
    return Robot(local_map=local_map)


def on_circle(radius, count, centre=(0.0, 0.0), spread=0.0):
    """count map points exactly `radius` from centre straight ahead (+x), spread apart in angle."""
    angles = spread * (np.arange(count) - (count - 1) / 2)
    return np.column_stack([centre[0] + radius * np.cos(angles), centre[1] + radius * np.sin(angles)])


def test_the_laser_pose_includes_the_offset():
    config = MonitorConfig(laser_x=0.05, laser_yaw=math.pi / 2)
    np.testing.assert_allclose(config.laser_pose((1.0, 2.0, math.pi / 2)), (1.0, 2.05, math.pi), atol=1e-12)


def test_the_trigger_distance_is_inclusive_to_the_last_bit():
    assert exact([[0.35, 0.0]] * 3).decide() is not None
    assert exact([[math.nextafter(0.35, 1.0), 0.0]] * 3).decide() is None


def test_min_beams_points_are_needed():
    assert exact([[0.35, 0.0]] * 2).decide() is None
    assert exact([[0.35, 0.0]] * 2 + [[0.2, 0.1]]).decide() is not None


def test_map_points_seen_before_trigger_even_when_this_scan_sees_them_farther():
    robot = Robot()
    robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0))   # 0.34 m: triggers on this scan's returns
    assert robot.monitor.state == AWAITING_PLAN
    robot.monitor.new_goal()
    # A new goal forgets the plan, not the map: the pole still in it triggers with no new scan.
    assert robot.decide(pose=(0.11, 0.0, 0.0)) is not None


def test_triggers_at_the_trigger_distance_not_before():
    robot = Robot()
    assert robot.scan([(0.50, 0.0, 0.05)], (0.0, 0.0, 0.0)) is None      # surface at 0.45 m
    alert = robot.scan([(0.50, 0.0, 0.05)], (0.11, 0.0, 0.0))           # surface at 0.34 m
    assert alert is not None
    assert alert.d_ro == pytest.approx(0.34, abs=1e-3)
    assert alert.beams_in_range >= 3 and 'points ahead' in alert.reason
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
    robot = exact([[0.3, 0.0]] * 3)
    assert robot.decide(t=5.0) is not None
    assert robot.monitor.state == AWAITING_PLAN
    robot.map.add([[0.2, 0.0]] * 3)
    assert robot.decide(t=5.1) is None
    assert robot.decide(t=5.0 + CONFIG.plan_timeout_s) is None
    again = robot.decide(t=5.0 + CONFIG.plan_timeout_s + 1e-6)   # no answer: raised again, with the map now
    assert again is not None and 'raised again' in again.reason and len(again.obstacle_points) == 6
    assert robot.decide(t=5.0 + 2 * CONFIG.plan_timeout_s) is None           # its own timeout runs from here
    assert robot.decide(t=5.0 + 2 * CONFIG.plan_timeout_s + 2e-6) is not None


def test_following_the_path_the_known_obstacle_does_not_retrigger():
    robot = Robot()
    assert robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0)) is not None
    robot.monitor.path_received([(0.1 * k, 0.4) for k in range(15)])
    assert robot.monitor.state == FOLLOWING
    # Walking along the edge: the same pole even closer than the safe distance.
    assert robot.scan([(0.5, 0.0, 0.05)], (0.3, 0.15, 0.0)) is None


@pytest.mark.parametrize('distance, triggers', [(0.35, True), (math.nextafter(0.35, 1.0), False)])
def test_following_the_path_a_new_obstacle_triggers_at_the_trigger_distance(distance, triggers):
    robot = exact([[0.35, 0.0]] * 3)
    assert robot.decide() is not None
    robot.monitor.path_received([(0.0, 0.1 * k) for k in range(15)])
    robot.map.add([[0.0, -distance]] * 3)   # new, to the right, off the path
    robot.t += 1.0                          # past min_replan_interval_s since the first alert
    assert (robot.decide(goal=(3.0, -3.0)) is not None) is triggers


def test_after_the_path_a_known_obstacle_triggers_only_inside_the_safe_distance():
    robot = Robot()
    robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0))
    robot.monitor.path_received([(0.1, 0.0), (0.1, 0.1)])
    assert robot.monitor.pose_update((0.1, 0.1)) and robot.monitor.state == WALKING
    assert robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0)) is None            # 0.34 m, known


@pytest.mark.parametrize('distance, triggers', [(0.3, True), (math.nextafter(0.3, 1.0), False)])
def test_a_known_obstacle_triggers_at_exactly_the_safe_distance(distance, triggers):
    robot = exact([[0.35, 0.0]] * 3)
    robot.decide()
    robot.monitor.path_received([])                # walking again; those points are known now
    assert robot.decide(pose=(0.35 - distance, 0.0, 0.0)) is not None if triggers else \
        robot.decide(pose=(0.35 - distance, 0.0, 0.0)) is None


def test_a_new_goal_forgets_what_was_known_and_the_path():
    robot = Robot()
    robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0))
    robot.monitor.path_received([(0.1 * k, 0.4) for k in range(15)])
    robot.monitor.new_goal()
    assert robot.monitor.state == WALKING
    assert robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0)) is not None        # 0.34 m triggers again


def test_an_empty_path_means_walking_with_nothing_suppressed():
    robot = exact([[0.3, 0.0]] * 3)
    robot.decide()
    robot.monitor.path_received([])
    assert robot.monitor.state == WALKING
    robot.map.add([[0.0, 0.34]] * 3)
    assert robot.decide(goal=(0.0, 3.0)) is not None   # new points at 0.34 m trigger: the threshold is 0.35 m


def test_holding_nothing_triggers_until_a_new_goal():
    robot = exact([[0.1, 0.0]] * 5)
    robot.monitor.hold()
    assert robot.decide() is None
    robot.monitor.path_received([(0.0, 0.0), (0.1, 0.0)])
    assert robot.monitor.state == HOLDING
    robot.monitor.new_goal()
    assert robot.decide() is not None


STANDING = MonitorConfig(moved_in_scans=1)   # a pole moved into seen free space stands still after one scan


def test_map_points_close_to_the_rest_of_the_path_ask_for_a_new_plan():
    robot = Robot(STANDING)
    robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0))
    path = [(0.1, 0.1 * k) for k in range(5)] + [(0.1 * k, 0.4) for k in range(1, 15)] + [(1.4, 0.3), (1.4, 0.2)]
    robot.monitor.path_received(path)
    pose = (0.8, 0.4, 0.0)
    robot.t += 1.0                                          # past min_replan_interval_s since the first alert
    for _ in range(2):
        assert robot.scan([(1.4, -0.15, 0.05)], pose) is None  # surface 0.30 m from the last waypoint
    # surface 0.20 m from it: the path is unsafe (at once, or after a yield if it counted as moved in)
    alerts = [robot.scan([(1.4, -0.05, 0.05)], pose)]
    robot.t += CONFIG.yield_release_s
    alerts.append(robot.scan([(1.4, -0.05, 0.05)], pose))
    alert = next(a for a in alerts if a is not None)
    assert alert is not None and 'rest of the path' in alert.reason
    assert np.min(np.hypot(*(alert.obstacle_points - [0.45, 0.0]).T)) < 0.02  # the first pole is in it too


def test_an_obstacle_beside_the_middle_of_a_long_smoothed_segment_asks_for_a_new_plan():
    """A smoothed path's segments are long: the check measures to the segment, not to its two ends."""
    robot = Robot(STANDING)
    robot.scan([(0.5, 0.0, 0.05)], (0.11, 0.0, 0.0))
    robot.monitor.path_received([(0.1, 0.0), (0.1, 0.4), (2.0, 0.4)])
    pose = (0.3, 0.4, 0.0)
    robot.t += 1.0                                          # past min_replan_interval_s since the first alert
    for _ in range(2):
        assert robot.scan([(1.05, 0.05, 0.05)], pose) is None   # surface 0.30 m from the segment: kept
    # 0.20 m from it, 0.95 m from either end (at once, or after a yield if it counted as moved in)
    alerts = [robot.scan([(1.05, 0.15, 0.05)], pose)]
    robot.t += CONFIG.yield_release_s
    alerts.append(robot.scan([(1.05, 0.15, 0.05)], pose))
    alert = next(a for a in alerts if a is not None)
    assert alert is not None and 'rest of the path' in alert.reason


@pytest.mark.parametrize('after, raised', [(0.49, False), (0.5, True)])
def test_replans_are_capped_at_one_per_min_replan_interval(after, raised):
    """A path invalidated at once (a body walking across it) asks for a new plan no sooner than
    min_replan_interval_s (0.5 s) after the last alert; the deferral is said, the state is kept."""
    robot = exact([[0.1, 0.0]] * 5)
    first = robot.decide(t=10.0)
    assert first is not None
    robot.monitor.path_received([(0.0, 0.0), (0.0, 1.0)])
    robot.map.add([[0.15, 0.5]] * 3)            # new points 0.15 m from the path
    assert robot.decide(pose=(0.0, 0.0, math.pi / 2), goal=(0.0, 1.0), t=10.0 + after) is not None or not raised
    if not raised:
        assert robot.monitor.deferred and 'min_replan_interval_s' in robot.monitor.deferred
        assert robot.monitor.state == 'following'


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
        Robot().decide(pose=(math.nan, 0.0, 0.0))


# --- yielding to moving returns ------------------------------------------------------------------------------

def moving(points):
    """A Robot on an ExactMap holding points that moved in (a moving body's returns)."""
    local_map = ExactMap()
    local_map.add(points, moving=True)
    return Robot(local_map=local_map)


@pytest.mark.parametrize('offset, yields', [(CONFIG.yield_corridor_m - 1e-9, True), (CONFIG.yield_corridor_m, False)])
def test_moving_returns_within_the_corridor_ahead_make_the_robot_yield_with_no_alert(offset, yields):
    robot = moving([[0.5, offset]] * 5)                   # beside the straight line to the goal (3, 0)
    assert robot.decide() is None
    assert (robot.monitor.yielding is not None) == yields
    if yields:
        assert robot.monitor.yielding.points_in_way == 5 and 'standing until they have passed' in \
            robot.monitor.yielding.reason
        assert robot.monitor.yielding.closest_m == pytest.approx(math.hypot(0.5, offset))


@pytest.mark.parametrize('x, yields', [(CONFIG.yield_distance_m + CONFIG.yield_corridor_m - 1e-6, True),
                                       (CONFIG.yield_distance_m + CONFIG.yield_corridor_m + 1e-6, False)])
def test_the_way_ahead_ends_yield_distance_along_the_route(x, yields):
    robot = moving([[x, 0.0]] * 5)
    assert robot.decide() is None
    assert (robot.monitor.yielding is not None) == yields


def test_the_way_ahead_follows_the_path_round_its_corner():
    robot = exact([[0.1, 0.0]] * 5)
    robot.decide(t=1.0)
    robot.monitor.path_received([(0.0, 0.0), (0.0, 0.5), (2.0, 0.5)])
    robot.map.add([[0.4, 0.9]] * 5, moving=True)           # 0.4 m beside the path's second leg, 0.3 m along it
    robot.decide(pose=(0.0, 0.0, math.pi / 2), t=3.0)
    assert robot.monitor.yielding is not None
    robot = exact([[0.1, 0.0]] * 5)
    robot.decide(t=1.0)
    robot.monitor.path_received([(0.0, 0.0), (0.0, 0.5), (2.0, 0.5)])
    robot.map.add([[0.4, -0.3]] * 5, moving=True)          # 0.4 m from the straight line, not from the path
    robot.decide(pose=(0.0, 0.0, math.pi / 2), t=3.0)
    assert robot.monitor.yielding is None


@pytest.mark.parametrize('points', [[[-CONFIG.stand_hit_m, 0.0]] * 5, [[0.0, CONFIG.stand_hit_m]] * 5,
                                    [[0.5, 0.2]] * 4])
def test_moving_returns_behind_beside_or_too_few_do_not_make_it_yield(points):
    robot = moving(points)
    assert robot.decide() is None and robot.monitor.yielding is None


def test_moving_returns_neither_trigger_nor_go_into_an_alert_and_static_ones_do():
    robot = moving([[0.3, 0.0]] * 5 + [[-0.5, 0.6]] * 3)   # inside the trigger distance, but moving
    assert robot.decide(t=1.0) is None and robot.monitor.yielding is not None
    robot.map.moving[:5] = False                          # the same returns standing still for moved_in_scans
    alert = robot.decide(t=1.0 + CONFIG.yield_release_s)
    assert alert is not None and robot.monitor.yielding is None
    assert len(alert.obstacle_points) == 5 and np.all(alert.obstacle_points == [0.3, 0.0])


def test_moving_returns_do_not_invalidate_the_path():
    robot = exact([[0.3, 0.0]] * 5)                        # the first alert; 0.30 m from the path: kept
    assert robot.decide(t=10.0) is not None
    robot.monitor.path_received([(0.0, 0.0), (0.0, 2.0)])
    robot.map.add([[0.15, 1.9]] * 3, moving=True)          # 0.15 m from the path, 1.9 m ahead: beyond the way
    assert robot.decide(pose=(0.0, 0.0, math.pi / 2), goal=(0.0, 2.0), t=12.0) is None
    assert robot.monitor.yielding is None and robot.monitor.state == FOLLOWING
    robot.map.moving[-3:] = False
    assert robot.decide(pose=(0.0, 0.0, math.pi / 2), goal=(0.0, 2.0), t=13.0) is not None


def test_an_unanswered_alert_is_raised_again_while_the_robot_stands_for_a_moving_body():
    """The planner waits no_path_timeout_s for a safe path and sees a new board only with a raised-again alert:
    a paper_with_walker run that stood 8 s beside the walker after its alert saw one board in 15 s and gave
    the goal up (f3b2ebd)."""
    robot = exact([[0.3, 0.0]] * 5)
    assert robot.decide(t=5.0) is not None                     # the alert; no plan comes
    robot.map.add([[-0.2, 0.1]] * 2, moving=True)             # a body at the robot's side
    assert robot.decide(t=5.0 + CONFIG.plan_timeout_s) is None     # awaiting the plan (the robot stands)
    again = robot.decide(t=5.0 + CONFIG.plan_timeout_s + 1e-6)
    assert again is not None and 'raised again' in again.reason
    assert robot.monitor.yielding is not None                 # and the robot still stands for the body
    assert len(again.obstacle_points) == 5                    # the body's returns are not in it


def test_a_body_at_arm_s_length_while_the_plan_is_awaited_holds_the_robot_after_the_plan_comes():
    """The planner may take seconds (no safe path while a person is in the only gap): the bodies are tracked
    and the arm's-length stand is said on /foql/yield meanwhile, so a body that was at the robot's side while
    it waited and went behind it as the plan came still holds it near_release_s."""
    robot = exact([[0.3, 0.0]] * 5)
    assert robot.decide(t=5.0) is not None                    # the alert; its plan is awaited
    robot.map.add([[-0.1, 0.2]] * 2, moving=True)             # a body at the robot's side, 0.22 m
    assert robot.decide(t=6.0) is None
    assert robot.monitor.yielding is not None and 'within 0.3 m of the robot' in robot.monitor.yielding.reason
    robot.map.points, robot.map.moving = robot.map.points[:5], robot.map.moving[:5]   # gone behind the robot
    robot.map.reported = robot.map.reported[:5]
    robot.monitor.path_received([(0.0, -0.4), (0.6, -0.4)])
    robot.decide(t=6.0 + CONFIG.near_release_s - 0.05)
    assert robot.monitor.yielding is not None


@pytest.mark.parametrize('clear_for, yielding', [(0.49, True), (0.5, False)])
def test_the_robot_walks_on_once_the_way_has_been_clear_for_yield_release_s(clear_for, yielding):
    robot = moving([[0.5, 0.0]] * 5)
    robot.decide(t=1.0)
    robot.map.moving[:] = False
    robot.map.points[:] = [5.0, 5.0]                       # gone
    robot.decide(t=1.0 + clear_for)
    assert (robot.monitor.yielding is not None) == yielding


def body_at(offset, t, robot):
    """The ExactMap holds only a moving body's 5 returns, offset beside the straight way ahead at x = 0.5."""
    robot.map.points, robot.map.reported, robot.map.moving = (np.array([[0.5, offset]] * 5), np.zeros(5, bool),
                                                              np.ones(5, bool))
    robot.decide(t=t)
    return robot.monitor.yielding


@pytest.mark.parametrize('before, now, yields', [
    (0.7 + CONFIG.approach_margin_m + 1e-6, 0.7, True),    # coming closer by more than the margin
    (0.7 + CONFIG.approach_margin_m - 1e-6, 0.7, False),   # less: standing or walking along the way
    (0.6, 0.7, False),                                     # walking away
    (0.5, CONFIG.approach_corridor_m, False),              # coming closer, but not yet within the corridor
])
def test_a_body_coming_closer_within_approach_corridor_makes_the_robot_yield(before, now, yields):
    robot = moving([[0.5, before]] * 5)
    assert body_at(before, 1.0, robot) is None
    body_at(now, 1.0 + CONFIG.approach_window_s / 2, robot)    # too recent to compare with
    assert (body_at(now, 1.0 + CONFIG.approach_window_s, robot) is not None) == yields


@pytest.mark.parametrize('where', [(-1.0, 0.0), (0.0, 1.0), (0.6, -0.8)])   # behind, beside, ahead-right
@pytest.mark.parametrize('margin, yields', [(-1e-9, True), (0.0, False)])
def test_a_moving_body_closer_than_stand_hit_m_from_any_side_makes_the_robot_stand(where, margin, yields):
    direction = np.asarray(where) / np.hypot(*where)
    robot = moving([direction * (CONFIG.stand_hit_m + margin)] * 2)   # fewer than yield_min_points
    assert robot.decide() is None
    assert (robot.monitor.yielding is not None) == yields
    if yields:
        assert robot.monitor.yielding.yielding and 'within 0.3 m of the robot' in robot.monitor.yielding.reason
        assert robot.monitor.yielding.points_in_way == 2


@pytest.mark.parametrize('after, yields', [(0.26, False), (0.27, True)])
def test_a_body_too_near_is_carried_at_its_velocity_to_the_decision(after, yields):
    """Last seen 0.38 m behind and closing at 0.3 m/s, out of view since: 0.302 m away 0.26 s later, 0.299 m
    0.27 s later."""
    robot = lane_robot()
    walk_body(robot, (-0.5, 0.0), (0.3, 0.0), scans=5)            # velocity known; last seen at -0.38 m
    assert robot.monitor.yielding is None
    robot.map.points = np.empty((0, 2))
    robot.map.moving = robot.map.reported = np.zeros(0, bool)
    robot.decide(t=1.4 + after)
    assert (robot.monitor.yielding is not None) == yields


@pytest.mark.parametrize('after, stands', [(CONFIG.near_release_s - 0.05, True), (CONFIG.near_release_s, False)])
def test_a_body_lost_from_view_at_arm_s_length_holds_the_robot_near_release_s(after, stands):
    """Seen 0.2 m beside the robot, then gone (behind it, where the laser does not look): it stands until
    near_release_s after that scan, longer than yield_release_s."""
    assert CONFIG.near_release_s > CONFIG.yield_release_s + 0.05
    robot = moving([[0.0, 0.2]] * 2)
    robot.decide(t=1.0)
    assert 'within 0.3 m of the robot' in robot.monitor.yielding.reason
    robot.map.points = np.empty((0, 2))
    robot.map.moving = robot.map.reported = np.zeros(0, bool)
    robot.decide(t=1.0 + CONFIG.yield_release_s + 0.05)          # the corridor's release would walk on here
    assert robot.monitor.yielding is not None
    robot.decide(t=1.0 + after)
    assert (robot.monitor.yielding is not None) == stands


@pytest.mark.parametrize('usable, stands', [(CONFIG.blind_usable_fraction - 1e-9, True),
                                            (CONFIG.blind_usable_fraction, False)])
def test_a_blind_scan_makes_the_robot_stand_until_near_release_s_after_it_sees_again(usable, stands):
    """Nothing in the map: only the scan's unusable beams (a laser inside a walker gave none usable for
    2.4 s) say something may be at arm's length."""
    robot = moving([])
    robot.map.latest_usable_fraction = usable
    assert robot.decide(t=1.0) is None
    assert (robot.monitor.yielding is not None) == stands
    if stands:
        assert robot.monitor.yielding.yielding and 'the scan is blind' in robot.monitor.yielding.reason
        assert robot.monitor.yielding.points_in_way == 0 and robot.monitor.yielding.closest_m == math.inf
    robot.map.latest_usable_fraction = 1.0
    robot.decide(t=1.0 + CONFIG.near_release_s - 0.05)
    assert (robot.monitor.yielding is not None) == stands
    robot.decide(t=1.0 + CONFIG.near_release_s)
    assert robot.monitor.yielding is None


@pytest.mark.parametrize('inside, stands', [(CONFIG.min_beams, True), (CONFIG.min_beams - 1, False)])
def test_returns_inside_the_footprint_make_the_robot_stand_until_near_release_s_after(inside, stands):
    """The map keeps no return inside the robot's footprint (mark_min_range_m), so no body is tracked there:
    paper_with_walker's walker, coming from behind the robot through the 120 degrees the laser does not see,
    was first seen at 0.02-0.08 m, by 11-32 beams a scan (a recording, docs/planner.md). min_beams of them
    stand the robot; fewer are noise."""
    robot = moving([])
    robot.map.latest_footprint_ranges = np.linspace(0.12, 0.05, inside)
    assert robot.decide(t=1.0) is None
    assert (robot.monitor.yielding is not None) == stands
    if stands:
        assert robot.monitor.yielding.yielding and "inside the robot's footprint" in robot.monitor.yielding.reason
        assert robot.monitor.yielding.points_in_way == inside and robot.monitor.yielding.closest_m == 0.05
    robot.map.latest_footprint_ranges = np.empty(0)
    robot.decide(t=1.0 + CONFIG.near_release_s - 0.05)
    assert (robot.monitor.yielding is not None) == stands
    robot.decide(t=1.0 + CONFIG.near_release_s)
    assert robot.monitor.yielding is None


def test_the_arm_s_length_hold_outlasts_a_new_goal_and_stops_walking_out():
    """A new goal does not move the body, and walking out of a lane waits for the hold to end."""
    robot = lane_robot(near_release_s=0.45)
    robot.map.latest_usable_fraction = 0.0
    robot.decide(t=0.9)                          # blind: held until t = 1.35
    robot.map.latest_usable_fraction = 1.0
    robot.monitor.new_goal()
    decisions = walk_body(robot, *LANE)          # t = 1.0 .. 1.5; without the hold it walks out from 1.3 on
    assert [out is not None for _, out in decisions] == [False] * 4 + [True] * 2
    assert all('the scan is blind' in yielding.reason for yielding, _ in decisions[:4])


# --- walking out of a moving body's way instead of standing in it ------------------------------------------

def walk_body(robot, start, velocity, scans=6, first=0):
    """The ExactMap holds a body's 5 moving returns, moving from start at velocity, one scan each 0.1 s from
    t = 1.0 (scans first .. first + scans - 1); the monitor decides on each, the robot standing at the origin,
    its goal (3, 0). Returns each scan's (yielding, walking_out)."""
    decisions = []
    for scan in range(first, first + scans):
        t = 1.0 + 0.1 * scan
        at = np.asarray(start, dtype=float) + np.asarray(velocity, dtype=float) * (t - 1.0)
        robot.map.points = np.repeat(at[None, :], 5, axis=0)
        robot.map.moving = np.ones(5, bool)
        robot.map.reported = np.zeros(5, bool)
        robot.decide(t=t)
        decisions.append((robot.monitor.yielding, robot.monitor.walking_out))
    return decisions


def lane_robot(**changes):
    return Robot(local_map=ExactMap(), config=MonitorConfig(**changes)) if changes else moving([])


LANE = ((0.02, -0.44), (0.0, 0.15))   # 0.02 m ahead of the robot, 0.44 m beside the way, crossing it


def walking_clearance(start, velocity, last_seen_after_s, speed=CONFIG.walk_on_speed_m_s):
    """The body's nearest approach to a robot walking from the origin along +x (speed 0: standing), at the
    prediction's times, the body last seen last_seen_after_s after it was at start."""
    times = np.arange(0.0, CONFIG.prediction_horizon_s + 0.125, 0.25)
    body = np.asarray(start) + np.asarray(velocity) * (times[:, None] + last_seen_after_s)
    return float(np.hypot(body[:, 0] - speed * times, body[:, 1]).min())


def test_in_a_body_s_lane_the_robot_stands_until_its_velocity_is_known_then_walks_out_of_its_way():
    robot = lane_robot()
    # standing, it would pass 0.02 m from the robot's centre, walking on 0.23 m
    assert walking_clearance(*LANE, 0.3, speed=0.0) < CONFIG.stand_hit_m
    decisions = walk_body(robot, *LANE)
    # its velocity is known once seen for min_span_s (0.3 s, the 4th scan)
    assert [yielding is not None for yielding, _ in decisions] == [True] * 3 + [False] * 3
    assert [out is not None for _, out in decisions] == [False] * 3 + [True] * 3
    assert all(not out.yielding and 'walking out' in out.reason and out.points_in_way == 5
               for _, out in decisions[3:])


def test_a_body_walking_down_the_way_toward_the_robot_is_stood_for():
    robot = lane_robot()
    decisions = walk_body(robot, (1.0, 0.0), (-0.3, 0.0))     # walking on would meet it sooner
    assert all(yielding is not None and out is None for yielding, out in decisions)


def test_a_body_crossing_ahead_of_a_robot_outside_its_lane_is_stood_for():
    robot = lane_robot()
    decisions = walk_body(robot, (0.6, -0.44), (0.0, 0.15))   # standing keeps 0.6 m, walking on meets it
    assert all(yielding is not None and out is None for yielding, out in decisions)


def test_a_body_too_slow_to_predict_is_stood_for():
    robot = lane_robot()
    decisions = walk_body(robot, LANE[0], (0.0, CONFIG.min_body_speed_m_s * 0.9), scans=8)
    assert all(yielding is not None and out is None for yielding, out in decisions)


@pytest.mark.parametrize('margin, walks_out', [(-1e-9, False), (1e-9, True)])
def test_standing_is_unsafe_within_stand_hit_m(margin, walks_out):
    robot = lane_robot(stand_hit_m=walking_clearance(*LANE, 0.3, speed=0.0) + margin)
    decisions = walk_body(robot, *LANE, scans=4)
    assert (decisions[-1][1] is not None) == walks_out


@pytest.mark.parametrize('margin, walks_out', [(-1e-9, True), (1e-9, False)])
def test_walking_on_must_keep_walk_out_gain_m_more_than_standing(margin, walks_out):
    gain = walking_clearance(*LANE, 0.3) - walking_clearance(*LANE, 0.3, speed=0.0)
    robot = lane_robot(walk_out_gain_m=gain + margin)
    decisions = walk_body(robot, *LANE, scans=4)
    assert (decisions[-1][1] is not None) == walks_out


def test_walking_out_stops_once_the_body_is_closer_than_stand_hit_m():
    robot = lane_robot()
    decisions = walk_body(robot, *LANE, scans=12)    # it crosses toward the robot's centre at 0.15 m/s
    distances = [math.hypot(LANE[0][0], LANE[0][1] + 0.15 * 0.1 * scan) for scan in range(12)]
    assert [out is not None for _, out in decisions] == [False] * 3 + [d >= CONFIG.stand_hit_m
                                                                       for d in distances[3:]]
    assert decisions[-1][0].yielding and 'within 0.3 m of the robot' in decisions[-1][0].reason


def test_once_walking_out_the_robot_walks_on_while_that_keeps_no_less_than_standing():
    robot = lane_robot()
    walk_body(robot, *LANE, scans=4)
    assert robot.monitor.walking_out is not None
    gain = walking_clearance(*LANE, 0.4) - walking_clearance(*LANE, 0.4, speed=0.0)
    robot.monitor.config = MonitorConfig(walk_out_gain_m=gain + 0.05)   # out of reach for a new decision
    assert walk_body(robot, *LANE, scans=1, first=4)[-1][1] is not None
    robot = lane_robot(walk_out_gain_m=gain + 0.05)                      # as a new decision
    walk_body(robot, *LANE, scans=3)
    assert walk_body(robot, *LANE, scans=2, first=3)[-1][1] is None


# --- standing for a body coming at the route from beside or behind --------------------------------------

FROM_BEHIND = ((-0.2, 1.0), (0.2, -0.3))   # behind the robot's left shoulder, crossing the way ahead at x = 0.47


def test_a_body_coming_at_the_route_from_behind_is_stood_for_once_its_velocity_is_known():
    """It stays behind the robot (x < 0), where the way ahead (_yield) lets it be; standing it passes 0.39 m
    from the robot's centre, walking on 0.10 m (at the prediction's 0.25 s steps)."""
    assert walking_clearance(*FROM_BEHIND, 0.3) < 0.11 and walking_clearance(*FROM_BEHIND, 0.3, speed=0.0) > 0.38
    robot = lane_robot()
    decisions = walk_body(robot, *FROM_BEHIND)       # t = 1.0 .. 1.5, the body at x = -0.2 .. -0.1
    assert [yielding is not None for yielding, _ in decisions] == [False] * 3 + [True] * 3
    assert all(out is None for _, out in decisions)
    assert all(yielding.yielding and 'coming at the route from behind' in yielding.reason
               and yielding.points_in_way == 5 for yielding, _ in decisions[3:])


def test_a_body_catching_the_robot_up_from_behind_is_not_stood_for():
    """Standing, it meets the robot sooner than walking on does: the robot walks on (a body closing on a robot
    walking away from it is not the robot's contact, docs/sim.md)."""
    body = ((-0.6, 0.0), (0.3, 0.0))
    assert walking_clearance(*body, 0.3, speed=0.0) < walking_clearance(*body, 0.3) < CONFIG.stand_hit_m
    robot = lane_robot()
    assert all(yielding is None for yielding, _ in walk_body(robot, *body))


def test_a_body_coming_at_the_route_from_ahead_is_left_to_the_way_ahead():
    """1.5 m beside the way at x = 0.5, crossing toward it: walking on is predicted within stand_hit_m of it
    and standing 0.5 m, but a body beyond the robot's foot is the way ahead's (_yield), which lets it be until
    it comes within approach_corridor_m; standing for it there held the robot 1.2 m before person_crossing's
    person and then in its lane when it came back."""
    body = ((0.5, 1.5), (0.0, -0.3))
    assert walking_clearance(*body, 0.3) < CONFIG.stand_hit_m
    assert walking_clearance(*body, 0.3, speed=0.0) >= walking_clearance(*body, 0.3) + CONFIG.walk_out_gain_m
    robot = lane_robot()
    assert all(yielding is None for yielding, _ in walk_body(robot, *body))


@pytest.mark.parametrize('margin, stands', [(-1e-9, False), (1e-9, True)])
def test_walking_on_is_predicted_into_the_body_within_stand_hit_m(margin, stands):
    robot = lane_robot(stand_hit_m=walking_clearance(*FROM_BEHIND, 0.3) + margin)
    decisions = walk_body(robot, *FROM_BEHIND, scans=4)
    assert (decisions[-1][0] is not None) == stands


@pytest.mark.parametrize('margin, stands', [(-1e-9, True), (1e-9, False)])
def test_standing_must_keep_walk_out_gain_m_more_than_walking_on(margin, stands):
    gain = walking_clearance(*FROM_BEHIND, 0.3, speed=0.0) - walking_clearance(*FROM_BEHIND, 0.3)
    robot = lane_robot(walk_out_gain_m=gain + margin)
    decisions = walk_body(robot, *FROM_BEHIND, scans=4)
    assert (decisions[-1][0] is not None) == stands


def test_a_body_too_slow_to_predict_does_not_stop_a_robot_it_is_not_in_the_way_of():
    robot = lane_robot()
    slow = np.asarray(FROM_BEHIND[1]) * (CONFIG.min_body_speed_m_s * 0.9 / math.hypot(*FROM_BEHIND[1]))
    assert all(yielding is None for yielding, _ in walk_body(robot, FROM_BEHIND[0], slow, scans=8))


@pytest.mark.parametrize('after, stands', [(CONFIG.near_release_s - 0.05, True), (CONFIG.near_release_s + 1e-9, False)])
def test_a_body_coming_at_the_route_holds_the_robot_near_release_s_after_the_last_such_prediction(after, stands):
    """Its returns, seen less and less as it goes behind the robot, gave ever worse velocities: the hold
    outlasts them. (The hold's exact end is tested with the blind scan, at a time sum without rounding.)"""
    robot = lane_robot()
    walk_body(robot, *FROM_BEHIND, scans=4)          # the last scan (t = 1.3) stands for it
    robot.map.points = np.empty((0, 2))
    robot.map.moving = robot.map.reported = np.zeros(0, bool)
    robot.monitor.bodies.reset()                     # out of view: the track is gone
    robot.decide(t=robot.t + after)
    assert (robot.monitor.yielding is not None) == stands


def test_the_moving_returns_of_the_whole_window_are_found_beyond_the_monitor_s_reach():
    """The planner's goal checks leave these out: a body walking past a goal 3 m away is no obstacle there."""
    robot = Robot()
    static = (1.0, 1.0, 0.1)
    for _ in range(CONFIG.moved_in_scans + 10):
        robot.scan([static], (0.0, 0.0, 0.0))
    for step in range(5):
        robot.scan([static, (3.0, -0.5 + 0.03 * step, 0.2)], (0.0, 0.0, 0.0))
    moving = robot.monitor.moving_in_window()
    assert len(moving) >= CONFIG.yield_min_points
    # the body's front along its way from y = -0.5 to -0.38 (cells it left in its own shadow stay until seen)
    assert np.all(np.hypot(moving[:, 0] - 3.0, moving[:, 1] - np.clip(moving[:, 1], -0.5, -0.38)) <= 0.2 + 0.03)
    assert not len(robot.map.moved_in_points((0.0, 0.0), 2.0, CONFIG.moved_in_scans, CONFIG.moving_apart_m))
    for _ in range(CONFIG.moved_in_scans):                    # it stops: part of the room, as in update
        robot.scan([static, (3.0, -0.5 + 0.03 * 4, 0.2)], (0.0, 0.0, 0.0))
    assert not len(robot.monitor.moving_in_window())


def test_the_shipped_monitor_raises_an_unanswered_alert_again_several_times_while_the_planner_waits():
    """While no path exists (a person in the only gap) the planner waits no_path_timeout_s for a board with one,
    and each new board comes from an alert raised again after plan_timeout_s. The shipped files once said 10 s
    against 15 s, so a yield in between left the planner one board (paper_with_walker: goal given up)."""
    import pathlib
    import yaml
    from nao_foql_planner.foql_planner_node import SPECS
    config = pathlib.Path(__file__).resolve().parents[2] / 'ros2_ws/src/nao_foql_planner/config'
    monitor = yaml.safe_load((config / 'obstacle_monitor.yaml').read_text())['obstacle_monitor']['ros__parameters']
    planner = yaml.safe_load((config / 'foql_planner.yaml').read_text())['foql_planner']['ros__parameters']
    no_path_timeout_s = planner.get('no_path_timeout_s', next(s.default for s in SPECS if s.name == 'no_path_timeout_s'))
    assert no_path_timeout_s / monitor['plan_timeout_s'] >= 5, (monitor['plan_timeout_s'], no_path_timeout_s)
    assert monitor['plan_timeout_s'] == MonitorConfig().plan_timeout_s   # what docs/planner.md says
