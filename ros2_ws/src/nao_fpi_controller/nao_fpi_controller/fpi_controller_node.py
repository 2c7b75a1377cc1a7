"""ROS node `fpi_controller`: tracks /foql/path (or the straight line to the goal) on /cmd_vel_nav.

By default (`reference: progress`, tracker.py) the desired pose is the robot's
foot on the path and the robot walks it at 0.16 m/s forward, sideways and
turning at once, without stopping at corners; `reference: time` is the paper's
desired pose running along the path at walking_speed_mps.

The goal is the one in force on /foql/goal (foql_planner validates /goal_pose
and publishes what it accepts there; its stamp identifies it). The desired
trajectory is the avoidance path followed by the straight line from its end to
the goal, so `goal_reached` always means the mission goal; without an avoidance
path the robot tracks the straight line from where it is to the goal (paper
Fig. 15). A new goal drops the avoidance path at once and the robot walks from
where it stands; paths, alerts and statuses stamped before the goal in force
belong to an older goal and are ignored. After an obstacle alert the robot
stands until the plan arrives. An empty path means "no avoidance path": the
straight line. The robot stands while the goal is unreachable
(/foql/goal_status), while the obstacle monitor says to yield to something
moving in its way (/foql/yield: the newest scan's verdict, and any yield heard
within YIELD_HOLD_S whoever sent it, so a second publisher cannot release it) and while
/slam/pose is older than `pose_timeout`.

The command goes to /cmd_vel_nav, not to the robot: the safety stop
(nao_safety) republishes it on /cmd_vel or stops the robot.

A command is computed only from a pose at most `fresh_pose_age_s` old (one
scan period and a little) whose scan the obstacle monitor has checked
(/foql/monitor/checked): when FastSLAM or the monitor lags, the tick waits
for them instead of steering by an old belief or walking unwatched, and a
monitor silent for `pose_timeout` stops the robot. The simulator runs in
lockstep with the commands, so this also holds the simulated world to the
pace of perception: as fast as possible (real-time factor 0), FastSLAM dropped
scans (0.11 m RMSE) and the monitor's first alert came 0.3 m late without it.
Ticks that keep waiting for longer than `pose_timeout` (poses keep coming,
each too old or unchecked) command zero: after a stall the simulator's clock
runs free until the next command, and a controller waiting in silence for a
pose fresh on that clock left it free for good (the likely cause of a CI
failure: after a 3 s stall the robot stood for 40 s without a command).
"""
import math
import signal
import sys
from dataclasses import dataclass

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, Twist
from std_msgs.msg import Header
from nao_foql_msgs.msg import GoalStatus, ObstacleAlert, TrackingError, Yield
from nav_msgs.msg import Path
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time

from nao_fpi_controller import parameters
from nao_fpi_controller.controller import AXES, NODE_PARAMETER_RANGE, PAPER_GAINS, AxisGains, check_node_parameter
from nao_fpi_controller.limits import WalkLimits
from nao_fpi_controller.tracker import PathTracker, TrackerConfig, straight_line_path

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Goal decisions are events: several can come within milliseconds (a burst of bad goals), and a depth of 1
# would keep only the last; late joiners get the recent ones, which every reader matches to its goal by stamp.
GOAL_STATUS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
LIMIT_NAMES = ('max_forward_mps', 'max_backward_mps', 'max_lateral_mps', 'max_yaw_rate_rps')


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quaternion_z_w(yaw):
    return math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def _specs():
    defaults, limits = TrackerConfig(), WalkLimits()
    low, high = NODE_PARAMETER_RANGE
    specs = [
        parameters.Spec('cmd_vel_topic', '/cmd_vel_nav', 'where the command goes (the safety stop reads it)'),
        parameters.Spec('rate_hz', defaults.rate_hz, 'control rate; the GL sample time is 1 / rate_hz [Hz]',
                        low=0.1, high=1000.0),
        parameters.Spec('memory_s', defaults.memory_s, 'Grunwald-Letnikov short memory [s]', low=0.01, high=3600.0),
        parameters.Spec('reference', 'progress', 'how the desired pose moves: progress (the robot\'s foot on the '
                        'path, walking forward, sideways and turning at once) or time (the paper\'s: it runs '
                        'at walking_speed_mps and waits for a robot that lags); tracker.py', runtime=True),
        parameters.Spec('walking_speed_mps', 0.16, 'speed along the path (clamped to max_forward_mps; the paper '
                        'walks 0.1) [m/s]', runtime=True, low=0.001, high=10.0),
        parameters.Spec('heading_lookahead_m', defaults.heading_lookahead_m, 'progress: the heading is that of '
                        'the chord to the path point this far ahead [m]', runtime=True, low=0.01, high=5.0),
        parameters.Spec('approach_time_s', defaults.approach_time_s, 'progress: the speed is at most the '
                        'remaining length over this [s]', runtime=True, low=0.01, high=60.0),
        parameters.Spec('goal_tolerance_m', defaults.goal_tolerance_m, 'goal reached within this distance [m]',
                        runtime=True, low=0.001, high=10.0),
        parameters.Spec('max_lead_m', defaults.max_lead_m, 'time: the desired pose waits when the robot is this '
                        'far behind [m]', runtime=True, low=0.001, high=100.0),
        parameters.Spec('max_heading_lag_rad', defaults.max_heading_lag_rad, 'time: or when its heading lags by '
                        'more than this [rad]', runtime=True, low=0.001, high=math.pi),
        parameters.Spec('pose_timeout', 0.5, '/slam/pose older than this: zero velocity [s]', runtime=True,
                        low=0.001, high=60.0),
        parameters.Spec('fresh_pose_age_s', 0.15, 'a control tick with an older pose waits for the next one '
                        '(up to pose_timeout) [s]', runtime=True, low=0.001, high=60.0),
        parameters.Spec('require_monitor', True, 'walk only on poses whose scan the obstacle monitor has checked',
                        runtime=True),
    ]
    for axis in AXES:
        for term in ('kp', 'ki', 'alpha'):
            specs.append(parameters.Spec(f'{term}_{axis}', getattr(PAPER_GAINS, term),
                                         f'Eq. 9 {term} of the {axis} axis, in ({low:g}, {high:g})', runtime=True,
                                         low=low, high=high))
    for name in LIMIT_NAMES:
        specs.append(parameters.Spec(name, getattr(limits, name), 'NAO walking limit (limits.py)', runtime=True,
                                     low=0.001, high=10.0))
    return specs


SPECS = _specs()


@dataclass(frozen=True)
class Settings:
    """Everything the node's parameters set, validated as a whole (at start and on every change)."""
    cmd_vel_topic: str
    tracker: TrackerConfig
    pose_timeout_s: float
    fresh_pose_age_s: float
    require_monitor: bool

    @classmethod
    def from_values(cls, values):
        gains = tuple(AxisGains(**{term: check_node_parameter(f'{term}_{axis}', values[f'{term}_{axis}'])
                                   for term in ('kp', 'ki', 'alpha')}) for axis in AXES)
        limits = WalkLimits(**{name: values[name] for name in LIMIT_NAMES})
        tracker = TrackerConfig(rate_hz=values['rate_hz'], walking_speed_mps=values['walking_speed_mps'],
                                goal_tolerance_m=values['goal_tolerance_m'], memory_s=values['memory_s'],
                                max_lead_m=values['max_lead_m'], max_heading_lag_rad=values['max_heading_lag_rad'],
                                reference=values['reference'], heading_lookahead_m=values['heading_lookahead_m'],
                                approach_time_s=values['approach_time_s'], gains=gains, limits=limits)
        timeout = values['pose_timeout']
        if isinstance(timeout, bool) or not (isinstance(timeout, (int, float)) and math.isfinite(timeout)
                                             and timeout > 0.0):
            raise ValueError(f'pose_timeout must be a number > 0 s, got {timeout!r}')
        fresh = values['fresh_pose_age_s']
        if not fresh <= timeout:
            raise ValueError(f'fresh_pose_age_s ({fresh}) must not exceed pose_timeout ({timeout})')
        return cls(cmd_vel_topic=values['cmd_vel_topic'], tracker=tracker, pose_timeout_s=float(timeout),
                   fresh_pose_age_s=float(fresh), require_monitor=values['require_monitor'])


class FpiControllerNode(Node):
    def __init__(self):
        super().__init__('fpi_controller')
        self.settings = Settings.from_values(parameters.declare(self, SPECS))
        parameters.watch(self, SPECS, Settings.from_values, self.apply_settings)
        self.tracker = PathTracker(self.settings.tracker)
        self.pose = None
        self.pose_stamp = None
        self.goal = None
        self.goal_stamp = None      # identity of the goal in force (the planner's acceptance time)
        self.avoidance_path = None
        self.path_stamp = None      # stamp of the last path (the planner stamps it with its alert's stamp)
        self.holding = None         # reason the robot holds still, or None
        self.unreachable = False    # the planner gave up on the goal in force: stand until a new goal
        self.awaiting_plan = False  # an obstacle alert was raised and its path has not arrived yet
        self.tick_waiting = False   # a control tick waits for a fresh pose, or for the monitor to check it
        self.waiting_since = None   # when the ticks began to wait: past pose_timeout the robot is stood
        self.checked_stamp = None   # the newest scan stamp the obstacle monitor has checked
        self.yield_stamp = None     # the newest scan stamp of /foql/yield, and whether it says stand
        self.yielding = False
        self.yield_heard_at = None  # when (this node's clock) any message last said yield
        self.early = {}             # the newest alert and path not (yet) for the goal in force: they may
                                    # overtake /foql/goal on the way here, so they are looked at again
        self.cmd_publisher = self.create_publisher(Twist, self.settings.cmd_vel_topic, 10)
        self.error_publisher = self.create_publisher(TrackingError, '/fpi/error', 10)
        self.create_subscription(PoseWithCovarianceStamped, '/slam/pose', self.on_pose, 10)
        self.create_subscription(Path, '/foql/path', self.on_path, LATCHED)
        self.create_subscription(PoseStamped, '/foql/goal', self.on_goal, LATCHED)
        self.create_subscription(GoalStatus, '/foql/goal_status', self.on_goal_status, GOAL_STATUS_QOS)
        self.create_subscription(ObstacleAlert, '/foql/alert', self.on_alert, LATCHED)
        self.create_subscription(Header, '/foql/monitor/checked', self.on_checked, 10)
        self.create_subscription(Yield, '/foql/yield', self.on_yield, 10)
        self.create_timer(1.0 / self.settings.tracker.rate_hz, self.on_timer)
        self.create_timer(PUBLISHER_CHECK_PERIOD_S, self.check_yield_publishers)

    def apply_settings(self, settings, changed):
        self.settings = settings
        self.tracker.reconfigure(settings.tracker)
        self.get_logger().info(f'parameters changed ({", ".join(changed)}): applied from the next control step')

    def now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def for_goal_in_force(self, stamp):
        """Whether a message stamped `stamp` belongs to the goal in force (not to an older one)."""
        return self.goal_stamp is not None and stamp >= self.goal_stamp

    def on_pose(self, msg):
        pose = msg.pose.pose
        values = np.array([pose.position.x, pose.position.y, yaw_of(pose.orientation)])
        if not np.all(np.isfinite(values)):
            self.get_logger().warn(f'/slam/pose with a non-finite value {values.tolist()} ignored',
                                   throttle_duration_sec=5.0)
            return
        stamp = Time.from_msg(msg.header.stamp)
        if self.pose_stamp is not None and stamp < self.pose_stamp:
            self.get_logger().warn('pose time went backwards (simulator reset?): restarting the trajectory')
            self.pose, self.pose_stamp = values, stamp
            self.restart_trajectory()
            return
        self.pose, self.pose_stamp = values, stamp
        if self.goal is not None and not self.tracker.has_path and self.holding is None:
            self.restart_trajectory()
        if self.tick_waiting:
            self.on_timer()

    def on_yield(self, msg):
        stamp = Time.from_msg(msg.header.stamp)
        if msg.yielding:
            self.yield_heard_at = self.now_s()
        if self.yield_stamp is None or stamp > self.yield_stamp:
            self.yield_stamp, self.yielding = stamp, msg.yielding

    def yield_heard_recently(self):
        """A yield heard within YIELD_HOLD_S stands the robot, whatever newer verdicts say: rclpy does not say
        which publisher sent a message, so a second publisher on /foql/yield saying "walk" with newer stamps
        must not release the monitor's yield (any verdict that stands wins, as in the safety stop)."""
        return self.yield_heard_at is not None and 0.0 <= self.now_s() - self.yield_heard_at < YIELD_HOLD_S

    def check_yield_publishers(self):
        publishers = self.get_publishers_info_by_topic('/foql/yield')
        if len(publishers) > 1:
            names = ', '.join(sorted(f'{p.node_namespace.rstrip("/")}/{p.node_name}' for p in publishers))
            self.get_logger().warn(f'{len(publishers)} publishers on /foql/yield ({names}): any of them saying '
                                   f'yield stands the robot', throttle_duration_sec=10.0)

    def on_checked(self, msg):
        stamp = Time.from_msg(msg.stamp)
        if self.checked_stamp is None or stamp > self.checked_stamp:
            self.checked_stamp = stamp
        if self.tick_waiting:
            self.on_timer()

    def on_goal(self, msg):
        goal = np.array([msg.pose.position.x, msg.pose.position.y])
        if msg.header.frame_id != 'map' or not np.all(np.isfinite(goal)):
            self.get_logger().error(f'/foql/goal must be finite and in frame "map", got ({goal[0]}, {goal[1]}) '
                                    f'in "{msg.header.frame_id}": ignored, the goal in force stays')
            return
        self.goal, self.goal_stamp = goal, Time.from_msg(msg.header.stamp)
        self.avoidance_path, self.holding, self.awaiting_plan, self.unreachable = None, None, False, False
        self.get_logger().info(f'new goal ({goal[0]:.2f}, {goal[1]:.2f}): walking toward it from here')
        self.restart_trajectory()
        early, self.early = self.early, {}
        for handler, message in ((self.on_path, early.get('path')), (self.on_alert, early.get('alert'))):
            if message is not None:
                handler(message)

    def on_goal_status(self, msg):
        if msg.status == GoalStatus.UNREACHABLE and self.goal is not None \
                and self.for_goal_in_force(Time.from_msg(msg.goal.header.stamp)):
            self.unreachable = True
            self.hold(f'the goal is unreachable ({msg.reason})')

    def on_alert(self, msg):
        stamp = Time.from_msg(msg.header.stamp)
        if not self.for_goal_in_force(stamp):
            self.early['alert'] = msg
            return
        if msg.triggered and (self.path_stamp is None or stamp > self.path_stamp):
            self.awaiting_plan = True
            self.get_logger().info(f'obstacle alert (d_ro={msg.d_ro:.2f} m): standing until the plan arrives')

    def on_path(self, msg):
        stamp = Time.from_msg(msg.header.stamp)
        if not self.for_goal_in_force(stamp):
            self.early['path'] = msg
            return
        if self.unreachable or (self.path_stamp is not None and stamp < self.path_stamp):
            return  # an older plan arriving late, or a goal given up
        if msg.header.frame_id != 'map':
            self.hold(f'/foql/path must be in frame "map", got "{msg.header.frame_id}"')
            return
        points = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses]).reshape(-1, 2)
        if not np.all(np.isfinite(points)):
            self.hold('/foql/path has a non-finite waypoint')
            return
        self.awaiting_plan = False
        self.path_stamp = stamp
        self.avoidance_path = points if len(points) else None
        self.holding = None
        if len(points):
            self.get_logger().info(f'tracking an avoidance path of {len(points)} waypoints')
        self.restart_trajectory()

    def hold(self, reason):
        if self.holding != reason:
            self.get_logger().warn(f'holding still: {reason}')
        self.holding = reason
        self.tracker.clear()

    def restart_trajectory(self):
        """Track the avoidance path (if any) then the straight line to the goal, from now."""
        if self.goal is None or self.pose is None or self.holding is not None:
            return
        try:
            if self.avoidance_path is not None:
                rest = straight_line_path(self.avoidance_path[-1], self.goal)
                points = np.vstack([self.avoidance_path, rest[1:]])
            else:
                points = straight_line_path(self.pose, self.goal)
            self.tracker.set_path(points, self.now_s())
        except ValueError as error:
            if np.hypot(*(self.goal - self.pose[:2])) <= self.settings.tracker.goal_tolerance_m:
                self.tracker.clear()
                return
            self.hold(f'path rejected: {error}')

    def on_timer(self):
        stop = Twist()
        if self.pose is None:
            self.get_logger().info('waiting for /slam/pose', throttle_duration_sec=5.0)
            self.cmd_publisher.publish(stop)
            return
        now = self.get_clock().now()
        timeout = Duration(seconds=self.settings.pose_timeout_s)
        age = now - self.pose_stamp
        unchecked = self.settings.require_monitor and (self.checked_stamp is None
                                                        or self.checked_stamp < self.pose_stamp)
        silent = unchecked and (self.checked_stamp is None or now - self.checked_stamp > timeout)
        self.tick_waiting = age <= timeout and not silent and (
            age > Duration(seconds=self.settings.fresh_pose_age_s) or unchecked)
        if self.tick_waiting:
            if self.waiting_since is None or now < self.waiting_since:  # (or the clock went back)
                self.waiting_since = now
            if now - self.waiting_since > timeout:
                self.get_logger().warn(
                    f'no fresh, checked pose for {self.settings.pose_timeout_s:.2f} s: poses arrive too old or '
                    f'unchecked (this one {age.nanoseconds * 1e-9:.2f} s old, '
                    f'{"not checked yet" if unchecked else "checked"}; fresh_pose_age_s = '
                    f'{self.settings.fresh_pose_age_s:.2f} s): zero velocity until one is fresh',
                    throttle_duration_sec=2.0)
                self.cmd_publisher.publish(stop)
            return  # the next pose, or the monitor's check of this one, runs this tick
        self.waiting_since = None
        if age > timeout:
            self.get_logger().warn(f'/slam/pose is stale ({age.nanoseconds * 1e-9:.2f} s > '
                                   f'{self.settings.pose_timeout_s:.2f} s): zero velocity',
                                   throttle_duration_sec=2.0)
            self.cmd_publisher.publish(stop)
            return
        if silent:
            self.get_logger().warn(f'the obstacle monitor has checked no scan for more than '
                                   f'{self.settings.pose_timeout_s:.2f} s (/foql/monitor/checked): zero velocity',
                                   throttle_duration_sec=2.0)
            self.cmd_publisher.publish(stop)
            return
        if not self.tracker.has_path or self.awaiting_plan or self.yielding or self.yield_heard_recently():
            self.cmd_publisher.publish(stop)
            return
        try:
            command = self.tracker.update(self.pose, self.now_s())
        except ValueError as error:
            self.get_logger().warn(f'tracker step rejected ({error}): restarting the trajectory')
            self.restart_trajectory()
            self.cmd_publisher.publish(stop)
            return
        twist = Twist()
        twist.linear.x, twist.linear.y, twist.angular.z = command.vx, command.vy, command.wz
        self.cmd_publisher.publish(twist)
        self.error_publisher.publish(self.tracking_error(command, twist))

    def tracking_error(self, command, twist):
        msg = TrackingError()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = 'base_link'
        msg.longitudinal_error = command.longitudinal_error
        msg.lateral_error = command.lateral_error
        msg.heading_error = command.heading_error
        msg.position_error = command.position_error
        desired = command.desired_pose
        msg.desired_pose.position.x, msg.desired_pose.position.y = float(desired[0]), float(desired[1])
        msg.desired_pose.orientation.z, msg.desired_pose.orientation.w = quaternion_z_w(float(desired[2]))
        correction = command.correction
        msg.correction.linear.x, msg.correction.linear.y = float(correction[0]), float(correction[1])
        msg.correction.angular.z = float(correction[2])
        msg.command = twist
        msg.goal_reached = command.goal_reached
        msg.goal.x, msg.goal.y = float(self.goal[0]), float(self.goal[1])
        return msg


YIELD_HOLD_S = 0.25
"""A yield heard this recently stands the robot [s]: two and a half scans of the monitor, which says it with
every scan; the robot walks on this much later than the monitor's release."""
PUBLISHER_CHECK_PERIOD_S = 1.0

SPIN_PERIOD_S = 0.1
"""The longest a stop signal waits to be noticed [s, wall]."""


def main(args=None):
    """Spin the node until SIGINT/SIGTERM (exit 0); exit code 2 if its parameters are refused.

    The signal is only recorded: rclpy's own handlers shut the context down inside the signal, under a
    publishing callback (exit 1, a traceback), and the node must be destroyed before rclpy shuts down so
    that Fast DDS removes its shared-memory segments.
    """
    received = []
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda number, _frame: received.append(number))
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = FpiControllerNode()
    except (ValueError, rclpy.exceptions.ParameterException) as error:
        print(f'fpi_controller: refusing to start: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not received:
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
