"""obstacle_monitor in a real rclpy graph: the local map it owns, alerts for the goal in force, bad scans,
goal changes and unreachable goals, runtime parameters, standing for a moving body and walking out of its way."""
import math
import signal

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import GoalStatus, ObstacleAlert
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Header

from nao_foql_planner.obstacle_monitor import MonitorConfig
from test_obstacle_monitor import ANGLE_MIN, BEAMS, INCREMENT, scan_of_poles

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
MODULE = 'nao_foql_planner.obstacle_monitor_node'
POLE = (0.5, 0.0, 0.05)


class Monitor:
    """The monitor node under test, fed scans and their poses as the simulator and FastSLAM would."""

    def __init__(self, graph, *params):
        args = ['--ros-args']
        for param in params:
            args += ['-p', param]
        self.graph = graph
        self.process = graph.start_module('obstacle_monitor', MODULE, *args)
        node = graph.node
        self.scans = node.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
        self.poses = node.create_publisher(PoseWithCovarianceStamped, '/slam/pose', 10)
        self.goals = node.create_publisher(PoseStamped, '/foql/goal', LATCHED)
        self.paths = node.create_publisher(Path, '/foql/path', LATCHED)
        self.statuses = node.create_publisher(GoalStatus, '/foql/goal_status', LATCHED)
        self.alerts = graph.subscribe('/foql/alert', ObstacleAlert, LATCHED)
        self.maps = graph.subscribe('/foql/local_map', OccupancyGrid, LATCHED)
        for publisher, topic in ((self.scans, '/scan'), (self.poses, '/slam/pose'), (self.goals, '/foql/goal'),
                                 (self.paths, '/foql/path'), (self.statuses, '/foql/goal_status')):
            graph.spin_until(lambda p=publisher: p.get_subscription_count() > 0, 30.0, f'the monitor on {topic}')
        self.t = 1000.0  # stamps of our own, in seconds

    def stamp(self, t=None):
        t = self.t if t is None else t
        return rclpy_time(t)

    def send_goal(self, x=3.0, y=0.0, t=None):
        goal = PoseStamped()
        goal.header.frame_id = 'map'
        goal.header.stamp = self.stamp(t)
        goal.pose.position.x, goal.pose.position.y = x, y
        goal.pose.orientation.w = 1.0
        taken = self.log().count(f'goal ({x:.2f}, {y:.2f}) in force')
        self.goals.publish(goal)
        self.graph.spin_until(lambda: self.log().count(f'goal ({x:.2f}, {y:.2f}) in force') > taken, 10.0,
                              'the goal taken')
        return goal

    def step(self, poles, pose, frame='laser', t=None, with_pose=True):
        """One scan of poles from pose, and FastSLAM's pose for it (same stamp)."""
        self.t = self.t + 0.1 if t is None else t
        scan = LaserScan()
        scan.header.frame_id = frame
        scan.header.stamp = self.stamp()
        scan.angle_min, scan.angle_increment = ANGLE_MIN, INCREMENT
        scan.angle_max = ANGLE_MIN + INCREMENT * (BEAMS - 1)
        scan.range_min, scan.range_max = 0.02, 5.6
        scan.ranges = scan_of_poles(poles, pose).astype(np.float32).tolist()
        self.scans.publish(scan)
        if with_pose:
            self.send_pose(pose)

    def send_pose(self, pose):
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = 'map'
        msg.header.stamp = self.stamp()
        msg.pose.pose.position.x, msg.pose.pose.position.y = pose[0], pose[1]
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(pose[2] / 2), math.cos(pose[2] / 2)
        self.poses.publish(msg)

    def send_path(self, points, stamp):
        path = Path()
        path.header.frame_id = 'map'
        path.header.stamp = stamp
        for x, y in points:
            pose = PoseStamped()
            pose.pose.position.x, pose.pose.position.y = float(x), float(y)
            path.poses.append(pose)
        self.paths.publish(path)

    def walk_until_alert(self, poles, start=0.0, goal_y=0.0):
        """Step forward 1 cm a scan until an alert comes; (alert, x of the scan that raised it)."""
        count = len(self.alerts)
        for x in np.arange(start, start + 0.5, 0.01):
            self.step(poles, (float(x), goal_y, 0.0))
            try:
                self.graph.spin_until(lambda: len(self.alerts) > count, 0.3, 'an alert')
            except TimeoutError:
                continue
            return self.alerts[-1], float(x)
        raise AssertionError(f'no alert while walking from {start} m\n{self.log()}')

    def log(self):
        return self.process.log_tail(300)


def rclpy_time(t):
    from builtin_interfaces.msg import Time
    return Time(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)) % 1_000_000_000)


def spin_briefly(graph, monitor):
    """Wait for the next map publication, after which the node has had time for what was sent before."""
    maps = len(monitor.maps)
    graph.spin_until(lambda: len(monitor.maps) > maps + 1, 10.0, 'two map publications')


@pytest.fixture
def monitor(ros_graph):
    return Monitor(ros_graph)


def test_the_local_map_is_published_latched_in_map_with_the_pole_in_it(monitor, ros_graph):
    timer = ros_graph.node.create_timer(0.1, lambda: monitor.step([POLE], (0.0, 0.0, 0.0)))  # best effort: repeat
    ros_graph.spin_until(lambda: monitor.maps and 100 in monitor.maps[-1].data, 20.0, 'a map with the pole')
    ros_graph.node.destroy_timer(timer)
    grid = monitor.maps[-1]
    assert grid.header.frame_id == 'map' and grid.info.resolution == pytest.approx(0.025)
    data = np.asarray(grid.data, dtype=np.int8).reshape(grid.info.height, grid.info.width)
    rows, cols = np.nonzero(data == 100)
    x = grid.info.origin.position.x + (cols + 0.5) * grid.info.resolution
    y = grid.info.origin.position.y + (rows + 0.5) * grid.info.resolution
    assert np.all(np.hypot(x - POLE[0], y - POLE[1]) <= POLE[2] + 0.025)
    assert np.count_nonzero(data == 0) > 1000  # the free space in front of the laser
    late = ros_graph.wait_for_messages('/foql/local_map', OccupancyGrid, qos=LATCHED)[0]  # a late subscriber
    assert late.info.width == grid.info.width


def test_each_map_comes_with_its_moving_returns_stamped_alike(monitor, ros_graph):
    """/foql/local_map/moving (PointCloud2 in map) holds the map's moving returns, stamped as the map is, so the
    planner can pair the two: a body walking in; a static pole never in it."""
    from sensor_msgs.msg import PointCloud2
    from nao_foql_planner.point_clouds import cloud_xy
    clouds = ros_graph.subscribe('/foql/local_map/moving', PointCloud2, LATCHED)
    checked = ros_graph.subscribe('/foql/monitor/checked', Header)

    def step_checked(poles):
        count = len(checked)
        monitor.step(poles, (0.0, 0.0, 0.0))
        ros_graph.spin_until(lambda: len(checked) > count, 10.0, 'the scan checked')

    timer = ros_graph.node.create_timer(0.1, lambda: monitor.step([POLE], (0.0, 0.0, 0.0)))  # until /checked is
    ros_graph.spin_until(lambda: checked, 20.0, 'a scan checked')                            # matched: repeat
    ros_graph.node.destroy_timer(timer)
    for _ in range(MonitorConfig().moved_in_scans + 5):
        step_checked([POLE])
    ros_graph.spin_until(lambda: len(monitor.maps) and clouds, 10.0, 'a map and its cloud')
    assert not len(cloud_xy(clouds[-1]))
    body = (2.5, -0.5, 0.2)                                   # beyond the monitor's reach round the robot
    for scan in range(5):
        step_checked([POLE, (body[0], body[1] + 0.03 * scan, body[2])])
    count = len(clouds)
    ros_graph.spin_until(lambda: len(clouds) > count + 1 and len(monitor.maps) >= 2, 10.0, 'a newer map and cloud')
    cloud = clouds[-1]
    assert cloud.header.frame_id == 'map'
    ros_graph.spin_until(lambda: any(grid.header.stamp == cloud.header.stamp for grid in monitor.maps), 10.0,
                         'the map stamped as the cloud')
    moving = cloud_xy(cloud)
    assert len(moving) >= MonitorConfig().yield_min_points
    # the body along its way (cells it left in its own shadow stay until seen)
    along = np.clip(moving[:, 1], body[1], body[1] + 0.12)
    assert np.all(np.hypot(moving[:, 0] - body[0], moving[:, 1] - along) <= body[2] + 0.03)


def test_an_alert_for_the_goal_in_force_at_the_trigger_distance(monitor, ros_graph):
    goal = monitor.send_goal()
    alert, x = monitor.walk_until_alert([POLE], start=0.08)
    assert alert.header.frame_id == 'map' and alert.d_ro <= 0.35 and alert.d_ro > 0.33
    assert (alert.header.stamp.sec, alert.header.stamp.nanosec) > (goal.header.stamp.sec, goal.header.stamp.nanosec)
    points = np.array([[p.x, p.y] for p in alert.obstacle_points])
    assert np.all(np.hypot(points[:, 0] - POLE[0], points[:, 1]) <= POLE[2] + 1e-3)


def test_without_a_goal_yet_ahead_is_the_heading(monitor, ros_graph):
    """The controller may walk toward a goal this node has not received yet: it watches the way anyway."""
    alert, _ = monitor.walk_until_alert([POLE], start=0.08)
    assert alert.d_ro <= 0.35


def test_scans_out_of_order_or_in_another_frame_are_dropped_with_a_warning(monitor, ros_graph):
    monitor.send_goal()
    timer = ros_graph.node.create_timer(0.1, lambda: monitor.step([POLE], (0.0, 0.0, 0.0)))  # stamps 1000.1, ...
    ros_graph.spin_until(lambda: monitor.maps and 100 in monitor.maps[-1].data, 20.0, 'the scans taken')
    ros_graph.node.destroy_timer(timer)
    monitor.step([POLE], (0.2, 0.0, 0.0), t=999.0)        # older than those: must not trigger
    ros_graph.spin_until(lambda: 'not after the last one' in monitor.log(), 10.0, 'the out-of-order warning')
    timer = ros_graph.node.create_timer(0.1, lambda: monitor.step([POLE], (0.2, 0.0, 0.0), frame='odom',
                                                                 t=monitor.t + 10.0))
    ros_graph.spin_until(lambda: 'in frame "odom"' in monitor.log(), 10.0, 'the frame warning')
    ros_graph.node.destroy_timer(timer)
    assert not monitor.alerts


def test_a_new_goal_during_avoidance_leaves_no_blind_state(monitor, ros_graph):
    monitor.send_goal()
    alert, x = monitor.walk_until_alert([POLE], start=0.08)
    monitor.send_path([(x, 0.1 * k) for k in range(8)], alert.header.stamp)
    ros_graph.spin_until(lambda: monitor.maps, 10.0, 'maps')
    monitor.t += 1.0
    monitor.send_goal(3.0, 0.1)  # a valid new goal: the known pole ahead must trigger at 0.35 m again
    count = len(monitor.alerts)
    monitor.step([POLE], (x, 0.0, 0.0))
    ros_graph.spin_until(lambda: len(monitor.alerts) > count, 10.0, 'an alert for the new goal')


def test_a_plan_that_comes_before_its_goal_is_validated_once_the_goal_comes(monitor, ros_graph):
    """Under load the latched /foql/goal reached the monitor 2 s late, after the plan it had asked for.

    The plan (stamped after the goal) must be followed, not dropped with the
    known pole re-alerting as if nothing had been planned.
    """
    goal_time = monitor.t
    alert, x = monitor.walk_until_alert([POLE], start=0.08)
    monitor.send_path([(x, 0.1 * k) for k in range(8)], alert.header.stamp)
    ros_graph.spin_until(lambda: 'it waits for the goal' in monitor.log(), 10.0, 'the plan kept')
    monitor.send_goal(t=goal_time)  # accepted before the alert, delivered after the plan
    count = len(monitor.alerts)
    for _ in range(3):
        monitor.step([POLE], (x, 0.0, 0.0))
    spin_briefly(ros_graph, monitor)
    assert len(monitor.alerts) == count, monitor.log()


def test_the_goal_in_force_delivered_again_keeps_the_plan(monitor, ros_graph):
    goal = monitor.send_goal()
    alert, x = monitor.walk_until_alert([POLE], start=0.08)
    monitor.send_path([(x, 0.1 * k) for k in range(8)], alert.header.stamp)
    ros_graph.spin_until(lambda: monitor.maps, 10.0, 'maps')
    monitor.goals.publish(goal)  # the same goal (same stamp) again: a second delivery, not a new goal
    count = len(monitor.alerts)
    for _ in range(3):
        monitor.step([POLE], (x, 0.0, 0.0))
    spin_briefly(ros_graph, monitor)
    assert len(monitor.alerts) == count, monitor.log()
    assert monitor.log().count('goal (3.00, 0.00) in force') == 1


def test_an_unreachable_goal_holds_the_monitor(monitor, ros_graph):
    goal = monitor.send_goal()
    monitor.statuses.publish(GoalStatus(status=GoalStatus.UNREACHABLE, goal=goal, reason='test'))
    ros_graph.spin_until(lambda: 'no alerts until a new goal' in monitor.log(), 10.0, 'the hold')
    for _ in range(5):
        monitor.step([POLE], (0.2, 0.0, 0.0))
    spin_briefly(ros_graph, monitor)
    assert not monitor.alerts


def test_runtime_parameters_are_validated_and_applied(monitor, ros_graph):
    refused = ros_graph.set_parameters('obstacle_monitor', trigger_distance=-1.0)[0]
    assert not refused.successful
    refused = ros_graph.set_parameters('obstacle_monitor', trigger_distance=0.25)[0]  # below the safe distance
    assert not refused.successful and 'safe_distance' in refused.reason
    assert not ros_graph.set_parameters('obstacle_monitor', map_resolution_m=0.05)[0].successful  # read-only
    assert ros_graph.get_parameters('obstacle_monitor', 'trigger_distance')['trigger_distance'] == 0.35
    assert ros_graph.set_parameters('obstacle_monitor', trigger_distance=0.5)[0].successful
    monitor.send_goal()
    alert, _ = monitor.walk_until_alert([POLE], start=0.0)
    assert 0.35 < alert.d_ro <= 0.5  # farther than the default trigger distance: the new value is in use


def test_a_second_scan_publisher_is_named(monitor, ros_graph):
    import rclpy
    other = rclpy.create_node('rogue_laser', context=ros_graph.context)
    other.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
    try:
        ros_graph.spin_until(lambda: '2 publishers on /scan' in monitor.log(), 20.0, 'the warning')
        assert 'rogue_laser' in monitor.log()
    finally:
        other.destroy_node()


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_exits_cleanly_while_scans_arrive(monitor, ros_graph, sig):
    monitor.send_goal()
    timer = ros_graph.node.create_timer(0.05, lambda: monitor.step([POLE], (0.0, 0.0, 0.0)))
    ros_graph.spin_until(lambda: monitor.maps and 100 in monitor.maps[-1].data, 20.0, 'scans arriving')
    monitor.process.popen.send_signal(sig)
    assert ros_graph.wait_for_exit(monitor.process, 30.0) == 0, monitor.log()
    ros_graph.node.destroy_timer(timer)
    assert 'Traceback' not in monitor.log() and 'terminate called' not in monitor.log()
    assert 'map updates: ' in monitor.log()  # what the updates cost, for the mission bench


def test_every_checked_scan_is_announced_with_its_stamp_after_its_alert(monitor, ros_graph):
    checked = ros_graph.subscribe('/foql/monitor/checked', Header)
    alert, _ = monitor.walk_until_alert([POLE], start=0.08)
    ros_graph.spin_until(lambda: any(h.stamp == alert.header.stamp for h in checked), 10.0, 'the check')
    stamps = [(h.stamp.sec, h.stamp.nanosec) for h in checked]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)


def test_a_body_crossing_the_standing_robot_s_lane_is_stood_for_then_walked_out_of(monitor, ros_graph):
    """/foql/yield: yielding while the body's velocity is unknown, then (yielding false, the reason said)
    walking out of its way once standing is predicted to leave the robot in it. The body is narrow: a
    0.2 m-radius one crossing there cannot be walked out of at 0.12 m/s, and since bf10dfa the local map sees
    its whole front moving (before, only its edges), so the monitor rightly stands for it."""
    from nao_foql_msgs.msg import Yield
    yields = ros_graph.subscribe('/foql/yield', Yield)
    checked = ros_graph.subscribe('/foql/monitor/checked', Header)
    monitor.send_goal(3.0, 0.0)

    def step_checked(poles):
        count = len(checked)
        monitor.step(poles, (0.0, 0.0, 0.0))
        ros_graph.spin_until(lambda: len(checked) > count, 10.0, 'the scan checked')

    for _ in range(5):                                    # the free space round the robot seen first
        step_checked([])
    ros_graph.spin_until(lambda: len(yields) >= 5, 10.0, 'a decision for each scan')
    first = len(yields)
    for scan in range(12):                                # a 0.05 m-radius body crossing the robot's place
        step_checked([(0.05, -0.6 + 0.015 * scan, 0.05)])
    ros_graph.spin_until(lambda: len(yields) >= first + 12, 10.0, 'a decision for each scan')
    states = ['Y' if y.yielding else 'W' if 'walking out' in y.reason else '.' for y in yields[first:]]
    assert ''.join(states).startswith('YYY') and 'W' in states, states
    walk_out = next(y for y in yields[first:] if 'walking out' in y.reason)
    assert not walk_out.yielding and walk_out.points_in_way >= MonitorConfig().yield_min_points
    assert 'walking out of a moving body' in monitor.log()
