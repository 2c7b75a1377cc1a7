"""fpi_controller in a real rclpy graph: the goal in force, paths by stamp, alerts, unreachable goals, bad input,
the watchdog, runtime parameters, shutdown."""
import math
import signal
import subprocess
import sys

import pytest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, Twist
from nao_foql_msgs.msg import GoalStatus, ObstacleAlert, TrackingError
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
MODULE = 'nao_fpi_controller.fpi_controller_node'


class Controller:
    """The controller under test, fed by the probe as the planner and FastSLAM would."""

    def __init__(self, graph, *args):
        self.graph = graph
        self.process = graph.start_module('fpi_controller', MODULE, *args)
        node = graph.node
        self.goals = node.create_publisher(PoseStamped, '/foql/goal', LATCHED)
        self.paths = node.create_publisher(Path, '/foql/path', LATCHED)
        self.alerts = node.create_publisher(ObstacleAlert, '/foql/alert', LATCHED)
        self.statuses = node.create_publisher(GoalStatus, '/foql/goal_status', LATCHED)
        self.poses = node.create_publisher(PoseWithCovarianceStamped, '/slam/pose', 10)
        self.checks = node.create_publisher(Header, '/foql/monitor/checked', 10)
        self.monitor_checks = True  # the obstacle monitor's announcement of each scan it checked
        self.pose = (0.0, 0.0, 0.0)
        self.pose_timer = node.create_timer(0.05, self.publish_pose)
        self.commands = graph.subscribe('/cmd_vel_nav', Twist)
        self.errors = graph.subscribe('/fpi/error', TrackingError)
        for publisher, topic in ((self.goals, '/foql/goal'), (self.paths, '/foql/path'),
                                 (self.alerts, '/foql/alert'), (self.statuses, '/foql/goal_status')):
            graph.spin_until(lambda p=publisher: p.get_subscription_count() > 0, 30.0, f'the controller on {topic}')

    def now(self):
        return self.graph.node.get_clock().now().to_msg()

    def publish_pose(self, stamp=None):
        """The pose (and, with monitor_checks, the monitor's check of its scan), stamped now or at `stamp`."""
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = 'map'
        msg.header.stamp = stamp or self.now()
        x, y, yaw = self.pose
        msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        self.poses.publish(msg)
        if self.monitor_checks:
            self.checks.publish(Header(stamp=msg.header.stamp, frame_id='map'))

    def send_goal(self, x, y, frame='map'):
        goal = PoseStamped()
        goal.header.frame_id = frame
        goal.header.stamp = self.now()
        goal.pose.position.x, goal.pose.position.y = x, y
        goal.pose.orientation.w = 1.0
        self.goals.publish(goal)
        return goal

    def send_path(self, points, stamp=None):
        path = Path()
        path.header.frame_id = 'map'
        path.header.stamp = stamp or self.now()
        for x, y in points:
            pose = PoseStamped()
            pose.header = path.header
            pose.pose.position.x, pose.pose.position.y = float(x), float(y)
            pose.pose.orientation.w = 1.0
            path.poses.append(pose)
        self.paths.publish(path)
        return path

    def send_alert(self, stamp=None):
        alert = ObstacleAlert(triggered=True, d_ro=0.35)
        alert.header.frame_id = 'map'
        alert.header.stamp = stamp or self.now()
        self.alerts.publish(alert)
        return alert

    def wait_for_command(self, predicate, what, timeout=20.0):
        self.commands.clear()
        self.graph.spin_until(lambda: any(predicate(c) for c in self.commands), timeout, what)

    def standing(self, count=5, timeout=20.0):
        """Whether the next `count` commands are all zero."""
        self.commands.clear()
        self.graph.spin_until(lambda: len(self.commands) >= count, timeout, f'{count} commands')
        return all(is_zero(c) for c in self.commands[:count])

    def wait_until_standing(self, count=3, timeout=20.0):
        self.commands.clear()
        self.graph.spin_until(lambda: len(self.commands) >= count and all(is_zero(c) for c in self.commands[-count:]),
                              timeout, f'{count} zero commands in a row')

    def log(self):
        return self.process.log_tail(200)


def forward(c):
    return c.linear.x > 0.05


def is_zero(c):
    return c.linear.x == 0.0 and c.linear.y == 0.0 and c.angular.z == 0.0


@pytest.fixture
def controller(ros_graph):
    return Controller(ros_graph)


def at(t):
    """builtin_interfaces Time of t seconds."""
    from builtin_interfaces.msg import Time
    return Time(sec=int(t), nanosec=int(round((t % 1) * 1e9)))


def sim_time_controller(ros_graph):
    """A controller on the test's /clock, its poses sent by the test only: (controller, /clock publisher)."""
    from rosgraph_msgs.msg import Clock
    clock = ros_graph.node.create_publisher(Clock, '/clock', 10)
    controller = Controller(ros_graph, '--ros-args', '-p', 'use_sim_time:=true')
    ros_graph.spin_until(lambda: clock.get_subscription_count() > 0, 30.0, 'the controller on /clock')
    ros_graph.node.destroy_timer(controller.pose_timer)
    return controller, clock


def test_drives_toward_the_goal_in_force_then_watchdog_stops_it(controller, ros_graph):
    controller.send_goal(2.0, 0.0)
    controller.wait_for_command(forward, 'a forward /cmd_vel_nav')
    moving = next(c for c in controller.commands if forward(c))
    assert abs(moving.linear.y) < 1e-6 and abs(moving.angular.z) < 1e-6  # goal straight ahead
    ros_graph.spin_until(lambda: controller.errors, 10.0, '/fpi/error')
    error = controller.errors[-1]
    assert error.header.frame_id == 'base_link' and not error.goal_reached
    # The default 'progress' reference: the desired pose is the robot's foot on the line (no lag along it),
    # and the robot walks it at the default 0.16 m/s, the NAO's top forward speed.
    assert abs(error.longitudinal_error) < 1e-6 and moving.linear.x == pytest.approx(0.16, abs=1e-3)
    assert (error.goal.x, error.goal.y) == (2.0, 0.0)
    ros_graph.node.destroy_timer(controller.pose_timer)  # the pose goes stale
    controller.wait_until_standing()
    ros_graph.spin_until(lambda: 'stale' in controller.log(), 10.0, 'the watchdog saying why')


def test_an_empty_path_for_the_goal_means_the_straight_line(controller, ros_graph):
    goal = controller.send_goal(2.0, 0.0)
    controller.send_path([], stamp=goal.header.stamp)
    controller.wait_for_command(forward, 'walking on after the empty path')
    assert 'holding' not in controller.log()


def test_an_alert_makes_it_stand_until_the_plan_then_it_follows_the_plan(controller, ros_graph):
    controller.send_goal(2.0, 0.0)
    controller.wait_for_command(forward, 'a forward command')
    alert = controller.send_alert()
    ros_graph.spin_until(lambda: 'standing until the plan arrives' in controller.log(), 10.0, 'the alert')
    assert controller.standing()
    controller.send_path([(0.0, 0.1 * k) for k in range(6)], stamp=alert.header.stamp)  # a path to the left
    controller.wait_for_command(lambda c: c.linear.y > 0.01 or c.angular.z > 0.05, 'a command to the left')


def test_it_stands_while_the_monitor_says_yield_and_walks_on_when_it_stops_saying_so(controller, ros_graph):
    from nao_foql_msgs.msg import Yield
    yields = ros_graph.node.create_publisher(Yield, '/foql/yield', 10)
    ros_graph.spin_until(lambda: yields.get_subscription_count() > 0, 30.0, 'the controller on /foql/yield')
    controller.send_goal(2.0, 0.0)
    controller.wait_for_command(forward, 'a forward command')

    def say(yielding, stamp):
        msg = Yield(yielding=yielding)
        msg.header.frame_id, msg.header.stamp = 'map', stamp
        yields.publish(msg)
    now = controller.now()
    say(True, now)
    assert controller.standing()
    say(False, at(now.sec - 1 + now.nanosec * 1e-9))      # an older scan's verdict changes nothing
    assert controller.standing()
    say(False, controller.now())
    controller.wait_for_command(forward, 'walking on after the yield')


def test_a_second_yield_publisher_saying_walk_with_newer_stamps_cannot_release_the_yield(controller, ros_graph):
    from nao_foql_msgs.msg import Yield
    monitor = ros_graph.node.create_publisher(Yield, '/foql/yield', 10)
    rogue = ros_graph.node.create_publisher(Yield, '/foql/yield', 10)
    ros_graph.spin_until(lambda: monitor.get_subscription_count() > 0 and rogue.get_subscription_count() > 0,
                         30.0, 'the controller on /foql/yield')
    controller.send_goal(2.0, 0.0)
    controller.wait_for_command(forward, 'a forward command')
    saying = {'monitor': True}
    # Each pose goes out after the verdicts on its scan, as the monitor checks a scan before the controller
    # uses its pose: with poses on their own timer, a test process stalled past the 0.25 s hold (a loaded CI
    # machine) could deliver a fresh pose before the monitor's next yield.
    ros_graph.node.destroy_timer(controller.pose_timer)

    def verdicts():
        now = controller.now()
        if saying['monitor']:
            msg = Yield(yielding=True)
            msg.header.frame_id, msg.header.stamp = 'map', now
            monitor.publish(msg)
        msg = Yield(yielding=False)          # "walk", always the newest stamp
        msg.header.frame_id, msg.header.stamp = 'map', at(now.sec + now.nanosec * 1e-9 + 0.05)
        rogue.publish(msg)
        controller.publish_pose(now)
    timer = ros_graph.node.create_timer(0.05, verdicts)
    ros_graph.spin_until(lambda: '2 publishers on /foql/yield' in controller.log(), 10.0, 'the warning')
    assert controller.standing(count=20)
    saying['monitor'] = False                # the monitor's release: the robot walks on
    controller.wait_for_command(forward, 'walking on after the release')
    ros_graph.node.destroy_timer(timer)


def test_a_new_goal_drops_the_avoidance_path_at_once(controller, ros_graph):
    goal = controller.send_goal(2.0, 0.0)
    controller.send_path([(0.0, 0.1 * k) for k in range(6)], stamp=goal.header.stamp)
    controller.wait_for_command(lambda c: c.linear.y > 0.01 or c.angular.z > 0.05, 'the avoidance path (left)')
    controller.send_goal(0.0, -2.0)  # to the right: the avoidance path to the left no longer matters
    # Every command computed for the new goal (its /fpi/error names the goal: a command of the old one still on
    # its way to a loaded probe is not one of them)
    ros_graph.spin_until(lambda: sum(e.goal.y == -2.0 for e in controller.errors) >= 10, 10.0,
                         '10 commands for the new goal')
    commands = [e.command for e in controller.errors if e.goal.y == -2.0]
    assert not any(c.linear.y > 0.005 or c.angular.z > 0.01 for c in commands), 'still going left'
    assert any(c.linear.y < -0.01 or c.angular.z < -0.05 for c in commands)


def test_paths_and_alerts_stamped_before_the_goal_are_ignored(controller, ros_graph):
    old = controller.now()
    controller.send_goal(2.0, 0.0)
    controller.wait_for_command(forward, 'a forward command')
    controller.send_alert(stamp=old)
    controller.send_path([(0.0, 0.1 * k) for k in range(6)], stamp=old)
    controller.wait_for_command(forward, 'still walking straight ahead')
    assert 'standing until' not in controller.log() and 'tracking an avoidance path' not in controller.log()
    assert all(abs(c.linear.y) < 1e-6 for c in controller.commands)


def test_an_unreachable_goal_holds_the_robot_until_a_new_goal(controller, ros_graph):
    goal = controller.send_goal(2.0, 0.0)
    controller.wait_for_command(forward, 'a forward command')
    status = GoalStatus(status=GoalStatus.UNREACHABLE, goal=goal, reason='no safe path: test')
    controller.statuses.publish(status)
    ros_graph.spin_until(lambda: 'the goal is unreachable' in controller.log(), 10.0, 'the hold')
    assert controller.standing()
    controller.send_path([(0.0, 0.1 * k) for k in range(6)], stamp=controller.now())  # a late path changes nothing
    assert controller.standing()
    controller.send_goal(1.0, 0.0)
    controller.wait_for_command(forward, 'walking to the new goal')


@pytest.mark.parametrize('x, frame', [(math.nan, 'map'), (2.0, 'odom')])
def test_a_bad_goal_in_force_is_ignored_with_a_log_line(controller, ros_graph, x, frame):
    controller.send_goal(2.0, 0.0)
    controller.wait_for_command(forward, 'a forward command')
    controller.send_goal(x, 1.0, frame)
    ros_graph.spin_until(lambda: 'the goal in force stays' in controller.log(), 10.0, 'the refusal')
    controller.wait_for_command(forward, 'still walking to (2, 0)')
    assert abs(controller.errors[-1].goal.y) < 1e-9


def test_a_goal_a_billion_metres_away_neither_allocates_nor_crashes(controller, ros_graph):
    controller.send_goal(1e9, 0.0)
    ros_graph.spin_until(lambda: 'refused (a typo, not a walk)' in controller.log(), 20.0, 'the refusal')
    assert controller.standing()
    assert controller.process.running()


def test_runtime_parameters_are_validated_and_applied(controller, ros_graph):
    for name, value in (('kp_longitudinal', -5.0), ('kp_longitudinal', 2.5), ('walking_speed_mps', 0.0)):
        assert not ros_graph.set_parameters('fpi_controller', **{name: value})[0].successful
    refused = ros_graph.set_parameters('fpi_controller', kp_heading=2.0)[0]
    assert not refused.successful and 'kp_heading' in refused.reason
    assert ros_graph.get_parameters('fpi_controller', 'kp_longitudinal', 'kp_heading') == \
        {'kp_longitudinal': 0.9, 'kp_heading': 0.9}
    assert not ros_graph.set_parameters('fpi_controller', rate_hz=20.0)[0].successful  # read-only
    refused = ros_graph.set_parameters('fpi_controller', reference='carrot')[0]
    assert not refused.successful and 'reference' in refused.reason and 'progress' in refused.reason
    assert ros_graph.set_parameters('fpi_controller', reference='time')[0].successful  # the paper's, at runtime
    assert ros_graph.get_parameters('fpi_controller', 'reference') == {'reference': 'time'}
    assert ros_graph.set_parameters('fpi_controller', walking_speed_mps=0.03, max_forward_mps=0.04)[0].successful
    controller.send_goal(2.0, 0.0)
    controller.wait_for_command(lambda c: c.linear.x > 0.01, 'walking')
    assert max(c.linear.x for c in controller.commands) <= 0.04 + 1e-9
    ros_graph.spin_until(lambda: 'parameters changed' in controller.log(), 10.0, 'the change logged')


def test_refuses_to_start_with_a_gain_outside_the_range(ros_graph):
    result = subprocess.run([sys.executable, '-m', MODULE, '--ros-args', '-p', 'kp_lateral:=1.5',
                             '-p', 'ki_lateral:=2.0'], capture_output=True, text=True, timeout=60, env=ros_graph.env)
    assert result.returncode == 2
    assert 'ki_lateral' in result.stderr


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_exits_cleanly(controller, ros_graph, sig):
    controller.send_goal(2.0, 0.0)
    controller.wait_for_command(forward, 'a forward command')
    controller.process.popen.send_signal(sig)
    assert ros_graph.wait_for_exit(controller.process, 20.0) == 0
    assert 'Traceback' not in controller.log() and 'terminate called' not in controller.log()


def test_a_tick_without_a_fresh_pose_waits_for_the_next_pose(ros_graph):
    """In sim time driven by the test: the command of a tick whose pose is older than fresh_pose_age_s
    comes only with the next pose (the simulator's lockstep then waits for localization)."""
    from rosgraph_msgs.msg import Clock
    controller, clock = sim_time_controller(ros_graph)

    def pose(t):
        controller.publish_pose(at(t))

    def stamp_s(msg):
        return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def answered(t, timeout):
        """Whether a control step of time t (its /fpi/error is stamped t) comes within timeout (wall)."""
        try:
            ros_graph.spin_until(lambda: any(abs(stamp_s(e) - t) < 1e-6 for e in controller.errors), timeout,
                                 f'the step of t = {t:.2f}')
            return True
        except TimeoutError:
            return False

    goal = controller.send_goal(2.0, 0.0)
    goal.header.stamp = at(10.0)
    controller.goals.publish(goal)
    t = 10.0
    while True:  # 10 Hz with a fresh pose each tick, until steps are computed (the goal has arrived)
        t = round(t + 0.1, 6)
        pose(t - 0.1)
        clock.publish(Clock(clock=at(t)))
        if answered(t, 2.0):
            break
        assert t < 20.0, controller.log()
    clock.publish(Clock(clock=at(t + 0.25)))   # the tick now has only the pose of t - 0.1: 0.35 s old
    steps = len(controller.errors)
    assert not answered(t + 0.25, 1.0) and len(controller.errors) == steps, 'a step from a pose too old'
    pose(t + 0.25)
    assert answered(t + 0.25, 10.0), 'the waiting tick was not answered by the next pose'


def test_a_silent_obstacle_monitor_holds_the_robot(controller, ros_graph):
    controller.send_goal(2.0, 0.0)
    controller.wait_for_command(forward, 'a forward command')
    controller.monitor_checks = False  # the monitor died or lags: poses come, checks do not
    controller.wait_until_standing()
    ros_graph.spin_until(lambda: 'the obstacle monitor has checked no scan' in controller.log(), 10.0, 'why')
    controller.monitor_checks = True
    controller.wait_for_command(forward, 'walking again once scans are checked')


def test_a_tick_that_keeps_waiting_stands_the_robot_instead_of_falling_silent(ros_graph):
    """The simulator's clock runs on without commands (its lockstep gave up after a stall) and every pose arrives
    0.25 s old: no tick ever has a fresh pose, yet poses keep coming, so neither pose_timeout nor the monitor's
    silence fires. The controller must not fall silent (nothing would hold the clock again: a stall for good, seen
    in CI); after pose_timeout of waiting it commands zero, says why, and walks again on a fresh pose."""
    import time
    from rosgraph_msgs.msg import Clock
    controller, clock = sim_time_controller(ros_graph)

    def tick(t, pose_age):
        """One 10 Hz step of a free-running clock, paced at real time, and the pose FastSLAM sends then."""
        clock.publish(Clock(clock=at(t)))
        controller.publish_pose(at(t - pose_age))
        paced = time.monotonic() + 0.1
        while time.monotonic() < paced:
            ros_graph.executor.spin_once(timeout_sec=0.02)

    def tick_until(condition, pose_age, t, what):
        start = t
        while not condition():
            t = round(t + 0.1, 6)
            tick(t, pose_age)
            assert t - start < 10.0, f'{what} within 10 s of clock\n{controller.log()}'
        return t

    goal = controller.send_goal(2.0, 0.0)
    goal.header.stamp = at(10.0)
    controller.goals.publish(goal)
    t = tick_until(lambda: any(forward(c) for c in controller.commands), 0.0, 10.0, 'walking on fresh poses')
    controller.commands.clear()
    t = round(t + 0.2, 6)  # so that the first pose 0.25 s old is still newer than the last fresh one
    t = tick_until(lambda: controller.commands, 0.25, t, 'a command while every pose is 0.25 s old')
    assert all(is_zero(c) for c in controller.commands), 'walked on a pose older than fresh_pose_age_s'
    ros_graph.spin_until(lambda: 'poses arrive too old' in controller.log(), 10.0, 'the reason, logged')
    tick_until(lambda: any(forward(c) for c in controller.commands), 0.0, t, 'walking again on fresh poses')
