"""foql_planner in a real rclpy graph: the goal rule, alert -> latched /foql/path + /foql/stats, honest ends,
runtime parameters, the service."""
import array
import itertools
import math
import pathlib
import signal
import subprocess
import sys

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import Point, PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import GoalStatus, LearningStats, ObstacleAlert, TrackingError, Yield
from nao_foql_msgs.srv import PlanPath
from nav_msgs.msg import OccupancyGrid, Path
from nao_foql_planner.smoothing import path_clearance, path_length
from rclpy.time import Time
from sensor_msgs.msg import PointCloud2
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
MODULE = 'nao_foql_planner.foql_planner_node'
PARAMS_FILE = pathlib.Path(__file__).resolve().parents[2] / 'ros2_ws/src/nao_foql_planner/config/foql_planner.yaml'
SAFE_DISTANCE = yaml.safe_load(PARAMS_FILE.read_text())['foql_planner']['ros__parameters']['safe_distance_m']


def pole_outline(x, y, radius=0.05, count=24):
    angles = np.linspace(0, 2 * np.pi, count, endpoint=False)
    return np.column_stack([x + radius * np.cos(angles), y + radius * np.sin(angles)])


PAPER_POINTS = np.vstack([pole_outline(0.6, 0.0), pole_outline(1.15, -0.3)])


class Planner:
    """The planner node under test, with the probe's publishers and what it published."""

    def __init__(self, graph, *params):
        args = ['--ros-args', '--params-file', str(PARAMS_FILE), '-p', 'use_landmarks:=false']
        for param in params:
            args += ['-p', param]
        self.graph = graph
        self.process = graph.start_module('foql_planner', MODULE, *args)
        self.goal_pose = graph.node.create_publisher(PoseStamped, '/goal_pose', 10)
        self.alerts = graph.node.create_publisher(ObstacleAlert, '/foql/alert', LATCHED)
        self.poses = graph.node.create_publisher(PoseWithCovarianceStamped, '/slam/pose', 10)
        self.maps = graph.node.create_publisher(OccupancyGrid, '/foql/local_map', LATCHED)
        self.moving = graph.node.create_publisher(PointCloud2, '/foql/local_map/moving', LATCHED)
        self.goals = graph.subscribe('/foql/goal', PoseStamped, LATCHED)
        self.statuses = graph.subscribe('/foql/goal_status', GoalStatus, LATCHED)
        self.paths = graph.subscribe('/foql/path', Path, LATCHED)
        self.stats = graph.subscribe('/foql/stats', LearningStats)
        for publisher, topic in ((self.goal_pose, '/goal_pose'), (self.alerts, '/foql/alert'),
                                 (self.poses, '/slam/pose'), (self.maps, '/foql/local_map'),
                                 (self.moving, '/foql/local_map/moving')):
            graph.spin_until(lambda p=publisher: p.get_subscription_count() > 0, 30.0, f'the planner on {topic}')
        graph.spin_until(lambda: graph.node.count_publishers('/foql/stats') > 0, 30.0, 'the planner publishing')

    def send_goal(self, x, y, frame='map', z=0.0):
        goal = PoseStamped()
        goal.header.frame_id = frame
        goal.header.stamp = self.graph.node.get_clock().now().to_msg()
        goal.pose.position.x, goal.pose.position.y, goal.pose.position.z = x, y, z
        goal.pose.orientation.w = 1.0
        count = len(self.statuses)
        self.goal_pose.publish(goal)
        self.graph.spin_until(lambda: len(self.statuses) > count, 20.0, 'a /foql/goal_status answer')
        return self.statuses[-1]

    def send_pose(self, x, y):
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = 'map'
        msg.header.stamp = self.graph.node.get_clock().now().to_msg()
        msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
        msg.pose.pose.orientation.w = 1.0
        self.poses.publish(msg)

    def send_alert(self, points, robot=(0.2, 0.0), stamp=None):
        msg = ObstacleAlert()
        msg.header.frame_id = 'map'
        msg.header.stamp = stamp or self.graph.node.get_clock().now().to_msg()
        msg.triggered = True
        msg.d_ro = 0.35
        msg.robot_pose.position.x, msg.robot_pose.position.y = robot
        msg.robot_pose.orientation.w = 1.0
        msg.obstacle_points = [Point(x=float(x), y=float(y)) for x, y in points]
        self.alerts.publish(msg)
        return msg

    def send_map(self, occupied_xy, resolution=0.025, origin=(-2.0, -2.0), cells=200, moving_xy=None,
                 moving_stamp=None):
        """The local map, and (moving_xy given) the monitor's moving returns in it, stamped as the map is
        unless moving_stamp says otherwise."""
        grid = OccupancyGrid()
        grid.header.frame_id = 'map'
        grid.header.stamp = self.graph.node.get_clock().now().to_msg()
        if moving_xy is not None:
            from std_msgs.msg import Header
            from nao_foql_planner.point_clouds import xy_cloud
            self.moving.publish(xy_cloud(moving_xy, Header(stamp=moving_stamp or grid.header.stamp, frame_id='map')))
        grid.info.resolution = resolution
        grid.info.width = grid.info.height = cells
        grid.info.origin.position.x, grid.info.origin.position.y = origin
        grid.info.origin.orientation.w = 1.0
        data = np.zeros((cells, cells), dtype=np.int8)
        for x, y in occupied_xy:
            data[int((y - origin[1]) / resolution), int((x - origin[0]) / resolution)] = 100
        grid.data = array.array('b', data.tobytes())
        self.maps.publish(grid)

    def log_count(self, text):
        return self.process.log_tail(400).count(text)


def path_points(path):
    return np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses]).reshape(-1, 2)


def stamp_of(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def shipped_optimum():
    """The referee's optimum on the board the node builds for PAPER_POINTS with its shipped parameters."""
    from nao_foql_planner.checkerboard import build_board
    from nao_foql_planner.config import PlannerConfig
    from nao_foql_planner.referee import optimal_steps
    shipped = yaml.safe_load(PARAMS_FILE.read_text())['foql_planner']['ros__parameters']
    config = PlannerConfig(**{name: shipped[name] for name in PlannerConfig.parameter_names() if name in shipped})
    return optimal_steps(build_board(PAPER_POINTS, (0.2, 0.0), (2.0, 0.0), config))


@pytest.fixture
def planner(ros_graph):
    return Planner(ros_graph)


@pytest.mark.parametrize('algorithm', ['traditional', 'optimized', 'foql', 'foql_plus', 'astar'])
def test_alert_gives_a_safe_latched_path_and_stats(ros_graph, algorithm):
    """With the shipped params file every learner, and the exact baseline, plans a safe path on the paper's
    obstacles."""
    planner = Planner(ros_graph, f'algorithm:={algorithm}')
    assert planner.send_goal(2.0, 0.0).status == GoalStatus.ACCEPTED
    alert = planner.send_alert(PAPER_POINTS)
    ros_graph.spin_until(lambda: planner.stats, 60.0, '/foql/stats')
    stats = planner.stats[0]
    assert stats.success, stats.message
    assert stats.algorithm == algorithm
    if algorithm == 'astar':
        assert stats.episodes == 0 and stats.episode_optimal == 0 and stats.path_steps == shipped_optimum()
    else:
        assert stats.episodes == len(stats.steps_per_episode) > 0
    if algorithm == 'foql_plus':
        assert stats.path_steps == shipped_optimum() and 1 <= stats.episode_optimal <= 15
    # A late subscriber (as `ros2 topic echo` started afterwards) gets the plan, stamped with its alert: the
    # checkerboard's cells on /foql/path_raw, the smoothed path the robot follows on /foql/path.
    raw_path = ros_graph.wait_for_messages('/foql/path_raw', Path, qos=LATCHED)[0]
    path = ros_graph.wait_for_messages('/foql/path', Path, qos=LATCHED)[0]
    assert path.header.frame_id == raw_path.header.frame_id == 'map'
    assert path.header.stamp == raw_path.header.stamp == alert.header.stamp
    raw = path_points(raw_path)
    assert len(raw) == stats.path_steps + 1
    # From the robot's cell, or the nearest safe cell when the robot stands inside the danger area.
    assert math.dist(raw[0], (0.2, 0.0)) <= 0.1 + 1e-6, raw[0]
    np.testing.assert_allclose(np.hypot(*np.diff(raw, axis=0).T), 0.1, atol=1e-6)
    clearance = np.min(np.hypot(*(raw[:, None, :] - PAPER_POINTS[None, :, :]).transpose(2, 0, 1)), axis=1)
    assert clearance.min() > SAFE_DISTANCE
    assert abs(raw[-1][1]) < 1e-6 and raw[-1][0] > 1.15  # back on the course beyond the obstacles
    smoothed = path_points(path)
    assert np.allclose(smoothed[[0, -1]], raw[[0, -1]])
    assert path_clearance(smoothed, PAPER_POINTS) > SAFE_DISTANCE  # along every segment, not only at waypoints
    assert path_length(smoothed) < 0.85 * path_length(raw)


def test_with_path_smoothing_off_the_robot_follows_the_raw_cell_path(ros_graph):
    planner = Planner(ros_graph, 'algorithm:=astar', 'path_smoothing:=false')
    assert planner.send_goal(2.0, 0.0).status == GoalStatus.ACCEPTED
    planner.send_alert(PAPER_POINTS)
    path = ros_graph.wait_for_messages('/foql/path', Path, qos=LATCHED)[0]
    raw = ros_graph.wait_for_messages('/foql/path_raw', Path, qos=LATCHED)[0]
    assert len(path.poses) == shipped_optimum() + 1
    assert np.array_equal(path_points(path), path_points(raw))


def test_an_accepted_goal_is_published_with_an_empty_path_that_cancels_the_old_plan(planner, ros_graph):
    first = planner.send_goal(2.0, 0.0)
    assert first.status == GoalStatus.ACCEPTED and first.reason == ''
    ros_graph.spin_until(lambda: planner.goals, 10.0, '/foql/goal')
    planner.send_alert(PAPER_POINTS)
    ros_graph.spin_until(lambda: planner.paths and len(planner.paths[-1].poses) > 0, 60.0, 'an avoidance path')
    second = planner.send_goal(1.0, 1.5)
    assert second.status == GoalStatus.ACCEPTED and 'cancelled' in second.reason
    ros_graph.spin_until(lambda: len(planner.goals) == 2, 10.0, 'the second /foql/goal')
    goal = planner.goals[-1]
    assert goal.header.frame_id == 'map' and (goal.pose.position.x, goal.pose.position.y) == (1.0, 1.5)
    assert stamp_of(goal) > stamp_of(planner.goals[0])
    ros_graph.spin_until(lambda: len(planner.paths[-1].poses) == 0, 10.0, 'the empty path of the new goal')
    assert planner.paths[-1].header.stamp == goal.header.stamp


@pytest.mark.parametrize('goal, words', [
    ((math.nan, 0.0, 'map'), 'non-finite'),
    ((1e9, 0.0, 'map'), 'farther than max_goal_distance_m'),
    ((2.0, 0.0, ''), 'frame_id is empty'),
    ((2.0, 0.0, 'odom'), 'no /slam/map_to_odom'),
    ((2.0, 0.0, 'world'), '"world"'),
])
def test_a_bad_goal_is_rejected_once_and_the_goal_in_force_stays(planner, ros_graph, goal, words):
    assert planner.send_goal(2.0, 0.0).status == GoalStatus.ACCEPTED
    ros_graph.spin_until(lambda: planner.goals, 10.0, '/foql/goal')
    x, y, frame = goal
    status = planner.send_goal(x, y, frame)
    assert status.status == GoalStatus.REJECTED
    assert words in status.reason and 'the goal in force (2.00, 0.00) stays' in status.reason
    ros_graph.spin_until(lambda: planner.log_count('goal rejected') == 1, 10.0, 'one log line')
    assert len(planner.goals) == 1  # nothing new on /foql/goal
    assert planner.log_count('goal rejected') == 1


def goals_in_danger(planner, centre=(2.0, 0.3), radius=0.3):
    """A function sending the next goal and returning its status: goals 0.015 m apart on a circle round centre,
    all distinct, so a goal accepted before the map had reached the planner (it is then in force, and the same
    goal again gets no answer) is never sent again."""
    tries = itertools.count()

    def status():
        angle = 0.05 * next(tries)
        return planner.send_goal(centre[0] + radius * math.cos(angle), centre[1] + radius * math.sin(angle)).status
    return status


def test_a_goal_in_the_danger_area_of_the_local_map_is_rejected(planner, ros_graph):
    planner.send_map(pole_outline(2.0, 0.3, radius=0.02))  # cell centres 0.29-0.33 m from (2, 0)
    goal_status = goals_in_danger(planner)                  # 0.28 m from the cells: until the map is there
    ros_graph.spin_until(lambda: goal_status() == GoalStatus.REJECTED, 20.0, 'the map reaching the planner')
    assert 'danger area' in planner.statuses[-1].reason
    assert planner.send_goal(2.0, -0.1).status == GoalStatus.ACCEPTED  # > 0.35 m from every occupied cell


def test_a_goal_beside_a_moving_body_is_accepted_and_beside_a_static_one_rejected(planner, ros_graph):
    """The map's cells that hold the monitor's moving returns (the cloud stamped as the map) are no obstacle to
    a goal: a person walking past it moves on. A cloud of another map's stamp says nothing of this map."""
    body = pole_outline(2.0, 0.3, radius=0.02)
    planner.send_map(body, moving_xy=body, moving_stamp=Time(seconds=1).to_msg())
    goal_status = goals_in_danger(planner)
    ros_graph.spin_until(lambda: goal_status() == GoalStatus.REJECTED, 20.0, 'the map reaching the planner')
    planner.send_map(body, moving_xy=body)
    ros_graph.spin_until(lambda: goal_status() == GoalStatus.ACCEPTED, 20.0,
                         'the map and its moving returns reaching the planner')
    planner.send_map(body, moving_xy=body[:12])            # half of it moving, half standing
    ros_graph.spin_until(lambda: goal_status() == GoalStatus.REJECTED, 20.0, 'the standing half in the danger area')


def test_a_second_publisher_of_moving_returns_makes_the_goal_checks_count_every_cell(planner, ros_graph):
    """rclpy does not say who sent a cloud, so a second publisher on /foql/local_map/moving (echoing the map's
    stamps) could take obstacles out of the goal checks: with two, every occupied cell counts again."""
    import rclpy
    body = pole_outline(2.0, 0.3, radius=0.02)
    timer = ros_graph.node.create_timer(0.2, lambda: planner.send_map(body, moving_xy=body))   # the monitor
    goal_status = goals_in_danger(planner)
    try:
        ros_graph.spin_until(lambda: goal_status() == GoalStatus.ACCEPTED, 20.0, 'the map and its moving returns')
        rogue = rclpy.create_node('rogue_cloud', context=ros_graph.context)
        rogue.create_publisher(PointCloud2, '/foql/local_map/moving', LATCHED)
        try:
            ros_graph.spin_until(lambda: goal_status() == GoalStatus.REJECTED, 20.0, 'every cell counting')
            assert planner.log_count('2 publishers on /foql/local_map/moving') > 0
            assert '/rogue_cloud' in planner.process.log_tail(400)
        finally:
            rogue.destroy_node()
        ros_graph.spin_until(lambda: goal_status() == GoalStatus.ACCEPTED, 20.0, 'the clouds trusted again')
    finally:
        ros_graph.node.destroy_timer(timer)


def test_a_body_walking_past_the_goal_does_not_end_the_mission(ros_graph):
    """goal_blocked_timeout_s counts only what stands there: a moving body beside the goal for longer is waited
    for; once it stands (the monitor says it is no longer moving), the timeout runs."""
    planner = Planner(ros_graph, 'goal_blocked_timeout_s:=0.5')
    planner.send_goal(2.0, 0.0)
    body = pole_outline(2.0, 0.0, radius=0.2)
    timer = ros_graph.node.create_timer(0.1, lambda: planner.send_map(body, moving_xy=body))
    began = ros_graph.node.get_clock().now()
    ros_graph.spin_until(lambda: (ros_graph.node.get_clock().now() - began).nanoseconds > 2.0e9, 10.0,
                         'an observation window of four timeouts')
    ros_graph.node.destroy_timer(timer)
    assert planner.statuses[-1].status == GoalStatus.ACCEPTED, planner.statuses[-1].reason
    planner.send_map(body, moving_xy=np.empty((0, 2)))
    ros_graph.spin_until(lambda: planner.statuses[-1].status == GoalStatus.UNREACHABLE, 20.0, 'UNREACHABLE')
    assert 'inside the danger area' in planner.statuses[-1].reason


def test_the_same_goal_twice_changes_nothing(planner, ros_graph):
    planner.send_goal(2.0, 0.0)
    ros_graph.spin_until(lambda: planner.goals, 10.0, '/foql/goal')
    planner.send_alert(PAPER_POINTS)
    ros_graph.spin_until(lambda: planner.paths and len(planner.paths[-1].poses) > 0, 60.0, 'an avoidance path')
    planner.goal_pose.publish(planner.goals[0])  # the same goal again (as a second publisher would send it)
    assert planner.send_goal(math.nan, 0.0).status == GoalStatus.REJECTED  # sent after it: it was handled
    assert len(planner.goals) == 1 and len(planner.paths[-1].poses) > 0


def test_a_goal_before_the_clock_is_decided_and_stamped_once_the_clock_runs(ros_graph):
    """bringup measures the time to the goal from the acceptance stamp: a goal accepted at 0 added the start-up."""
    from rosgraph_msgs.msg import Clock
    planner = Planner(ros_graph, 'use_sim_time:=true')
    goal = PoseStamped()
    goal.header.frame_id = 'map'
    goal.pose.position.x, goal.pose.orientation.w = 2.0, 1.0
    planner.goal_pose.publish(goal)
    ros_graph.spin_until(lambda: 'a goal came before /clock' in planner.process.log_tail(), 10.0, 'the goal kept')
    assert not planner.statuses and not planner.goals
    clock = ros_graph.node.create_publisher(Clock, '/clock', 10)
    ticks = iter(range(50, 10 ** 6))
    ros_graph.node.create_timer(0.02, lambda: clock.publish(Clock(clock=Time(seconds=next(ticks) * 0.1).to_msg())))
    ros_graph.spin_until(lambda: planner.statuses, 20.0, 'the goal decided')
    assert planner.statuses[-1].status == GoalStatus.ACCEPTED
    ros_graph.spin_until(lambda: planner.goals, 10.0, '/foql/goal')
    assert Time.from_msg(planner.goals[-1].header.stamp).nanoseconds >= 5 * 10 ** 9


def test_an_alert_from_before_the_goal_is_ignored(planner, ros_graph):
    before = ros_graph.node.get_clock().now().to_msg()
    planner.send_goal(2.0, 0.0)
    planner.send_alert(PAPER_POINTS, stamp=before)
    ros_graph.spin_until(lambda: 'raised before the goal in force' in planner.process.log_tail(), 10.0,
                         'the stale alert noticed')
    assert not planner.stats


def test_an_enclosed_robot_ends_the_mission_as_unreachable_after_no_path_timeout_s(ros_graph):
    planner = Planner(ros_graph, 'no_path_timeout_s:=1.5')
    planner.send_goal(2.0, 0.0)
    began = ros_graph.node.get_clock().now()
    planner.send_alert(pole_outline(0.2, 0.0, radius=0.5, count=64))  # the robot is safe inside, the target outside
    ros_graph.spin_until(lambda: planner.statuses[-1].status == GoalStatus.UNREACHABLE, 60.0, 'UNREACHABLE')
    waited = (ros_graph.node.get_clock().now() - began).nanoseconds * 1e-9
    status = planner.statuses[-1]
    assert 'no safe path for' in status.reason and 'no_path_timeout_s = 1.5 s' in status.reason
    assert waited >= 1.5 - 0.1, waited            # it waited (the probe's clock: up to a tick early)
    assert (status.goal.pose.position.x, status.goal.header.stamp) == (2.0, planner.goals[-1].header.stamp)
    assert all(len(p.poses) == 0 for p in planner.paths)  # never a path into the cage wall


def test_a_gap_that_clears_before_no_path_timeout_s_gives_a_path(ros_graph):
    """A person standing in the only gap: no path for now, the robot stands; the monitor raises the alert again
    with what it sees then, and the way round is planned."""
    planner = Planner(ros_graph, 'no_path_timeout_s:=30.0')
    planner.send_goal(2.0, 0.0)
    angles = np.linspace(0.6, 2 * np.pi - 0.6, 120)                  # a ring round the robot, its gap toward +x
    wall = np.column_stack([0.2 + 0.9 * np.cos(angles), 0.9 * np.sin(angles)])
    person = pole_outline(1.1, 0.0, radius=0.15)                       # in the gap
    planner.send_alert(np.vstack([wall, person]))
    ros_graph.spin_until(lambda: planner.log_count('the robot stands and plans again on the next alert') > 0, 30.0,
                         'the wait')
    assert all(len(p.poses) == 0 for p in planner.paths)           # no path into the person
    planner.send_alert(wall)                                        # the person has gone
    ros_graph.spin_until(lambda: any(len(p.poses) for p in planner.paths), 30.0, 'a path through the gap')
    assert planner.statuses[-1].status == GoalStatus.ACCEPTED


def test_a_goal_blocked_for_the_timeout_is_unreachable(ros_graph):
    planner = Planner(ros_graph, 'goal_blocked_timeout_s:=0.5')
    planner.send_goal(2.0, 0.0)
    planner.send_map(pole_outline(2.0, 0.0, radius=0.2))  # an obstacle seen around the goal after it was accepted
    ros_graph.spin_until(lambda: planner.statuses[-1].status == GoalStatus.UNREACHABLE, 20.0, 'UNREACHABLE')
    assert 'inside the danger area' in planner.statuses[-1].reason


def test_no_progress_ends_the_mission_as_unreachable(ros_graph):
    planner = Planner(ros_graph, 'progress_timeout_s:=1.5')
    planner.send_goal(2.0, 0.0)
    timer = ros_graph.node.create_timer(0.1, lambda: planner.send_pose(0.0, 0.0))  # a robot that never moves
    ros_graph.spin_until(lambda: planner.statuses[-1].status == GoalStatus.UNREACHABLE, 20.0, 'UNREACHABLE')
    ros_graph.node.destroy_timer(timer)
    assert 'no progress along the route' in planner.statuses[-1].reason


@pytest.mark.parametrize('yielding, reason, ends_with', [
    (True, 'a body in the way', 'of standing for moving bodies'),
    (False, "walking out of a moving body's way", 'of standing for moving bodies'),
    (False, '', 'no progress along the route')])     # "walk on": the robot walks, so the time is walking
def test_standing_for_moving_bodies_is_not_walking_time_but_has_a_budget(ros_graph, yielding, reason, ends_with):
    planner = Planner(ros_graph, 'progress_timeout_s:=1.5', 'yield_timeout_s:=4.0')
    yields = ros_graph.node.create_publisher(Yield, '/foql/yield', 10)
    ros_graph.spin_until(lambda: yields.get_subscription_count() > 0, 30.0, 'the planner on /foql/yield')
    planner.send_goal(2.0, 0.0)
    accepted = ros_graph.node.get_clock().now()

    def tick():                                   # a robot that stands, told to by the monitor
        planner.send_pose(0.0, 0.0)
        msg = Yield(yielding=yielding, points_in_way=12, closest_m=0.6, reason=reason)
        msg.header.frame_id = 'map'
        msg.header.stamp = ros_graph.node.get_clock().now().to_msg()
        yields.publish(msg)
    timer = ros_graph.node.create_timer(0.1, tick)
    ros_graph.spin_until(lambda: planner.statuses[-1].status == GoalStatus.UNREACHABLE, 30.0, 'UNREACHABLE')
    ros_graph.node.destroy_timer(timer)
    given_up = (ros_graph.node.get_clock().now() - accepted).nanoseconds * 1e-9
    assert ends_with in planner.statuses[-1].reason
    if ends_with != 'no progress along the route':
        assert given_up > 4.0                     # not at the 1.5 s walking budget


def test_a_robot_the_controller_says_is_at_the_goal_is_not_given_up(ros_graph):
    """Found live: bringup without --until-goal kept the graph up at the goal, and the planner gave the reached
    goal up 40 s later (no progress along a finished route), so bringup ended with exit 3."""
    planner = Planner(ros_graph, 'progress_timeout_s:=1.0')
    planner.send_goal(2.0, 0.0)
    errors = ros_graph.node.create_publisher(TrackingError, '/fpi/error', 10)
    ros_graph.spin_until(lambda: errors.get_subscription_count() > 0, 30.0, 'the planner on /fpi/error')
    at_goal = {'other_goal': False, 'ticks': 0}

    def tick():
        at_goal['ticks'] += 1
        planner.send_pose(1.98, 0.0)
        msg = TrackingError(goal_reached=True)
        msg.goal.x, msg.goal.y = (5.0, 0.0) if at_goal['other_goal'] else (2.0, 0.0)
        errors.publish(msg)
    timer = ros_graph.node.create_timer(0.1, tick)
    # No UNREACHABLE over 30 claims at 10 Hz, three times the budget.
    ros_graph.spin_until(lambda: at_goal['ticks'] >= 30, 20.0, '30 poses and tracking errors at the goal')
    assert all(s.status != GoalStatus.UNREACHABLE for s in planner.statuses)
    at_goal['other_goal'] = True             # "at a goal", but not the one in force: the budget runs
    ros_graph.spin_until(lambda: planner.statuses[-1].status == GoalStatus.UNREACHABLE, 20.0, 'UNREACHABLE')
    ros_graph.node.destroy_timer(timer)
    assert 'no progress along the route' in planner.statuses[-1].reason


def test_runtime_parameters_are_validated_and_applied(planner, ros_graph):
    refused = ros_graph.set_parameters('foql_planner', algorithm='nonsense')[0]
    assert not refused.successful and 'algorithm must be one of' in refused.reason
    out_of_range = ros_graph.set_parameters('foql_planner', max_episodes=0)[0]
    assert not out_of_range.successful
    assert ros_graph.get_parameters('foql_planner', 'algorithm', 'max_episodes') == \
        {'algorithm': 'foql', 'max_episodes': 200}
    assert ros_graph.set_parameters('foql_planner', algorithm='optimized', seed=7)[0].successful
    assert ros_graph.get_parameters('foql_planner', 'algorithm', 'seed') == {'algorithm': 'optimized', 'seed': 7}
    planner.send_goal(2.0, 0.0)
    planner.send_alert(PAPER_POINTS)
    ros_graph.spin_until(lambda: planner.stats, 60.0, '/foql/stats')
    assert planner.stats[0].algorithm == 'optimized' and planner.stats[0].seed == 7


def test_plan_service(planner, ros_graph):
    request = PlanPath.Request()
    request.start.position.x = 0.2
    request.start.orientation.w = 1.0
    request.goal = Point(x=2.0, y=0.0)
    request.obstacles = [Point(x=float(x), y=float(y)) for x, y in PAPER_POINTS]
    request.algorithm = 'optimized'
    response = ros_graph.call(PlanPath, '/foql/plan', request, timeout=60.0)
    assert response.success, response.message
    assert response.stats.algorithm == 'optimized'
    # The path the node would follow: smoothed (the shipped path_smoothing), from the start cell to the target.
    points = path_points(response.path)
    assert 2 <= len(points) < response.stats.path_steps + 1
    assert path_clearance(points, PAPER_POINTS) > SAFE_DISTANCE


def test_unknown_algorithm_refuses_to_start(ros_graph):
    result = subprocess.run([sys.executable, '-m', MODULE, '--ros-args', '-p', 'algorithm:=sarsa'],
                            capture_output=True, text=True, timeout=60, env=ros_graph.env)
    assert result.returncode == 2
    assert 'algorithm' in result.stderr and 'sarsa' in result.stderr


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_exits_cleanly_while_planning(planner, ros_graph, sig):
    planner.send_goal(2.0, 0.0)
    planner.send_alert(PAPER_POINTS)
    planner.process.popen.send_signal(sig)
    assert ros_graph.wait_for_exit(planner.process, 30.0) == 0, planner.process.log_tail()
    assert 'Traceback' not in planner.process.log_tail() and 'terminate called' not in planner.process.log_tail()
