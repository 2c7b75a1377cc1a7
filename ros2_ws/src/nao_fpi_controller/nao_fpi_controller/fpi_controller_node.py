"""ROS node `fpi_controller`: tracks /foql/path (or the straight line to /goal_pose) on /cmd_vel.

The desired trajectory is the avoidance path followed by the straight line from
its end to the goal, so `goal_reached` always means the mission goal. Without
an avoidance path the robot tracks the straight line from where it is to the
goal (paper Fig. 15). After an obstacle alert the robot stands until the
plan arrives, so it does not walk on toward the obstacle while the planner
learns. An empty path is the planner's "hold" (a failed plan):
the robot stands still until a new path or goal arrives. If /slam/pose is older
than `pose_timeout`, the command is zero and the node says why.
"""
import math
import sys

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, Twist
from nao_foql_msgs.msg import ObstacleAlert, TrackingError
from nav_msgs.msg import Path
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from nao_fpi_controller.controller import AXES, PAPER_GAINS, AxisGains, check_node_parameter
from nao_fpi_controller.limits import WalkLimits
from nao_fpi_controller.tracker import PathTracker, TrackerConfig, straight_line_path

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def quaternion_z_w(yaw):
    return math.sin(yaw / 2.0), math.cos(yaw / 2.0)


class FpiControllerNode(Node):
    def __init__(self):
        super().__init__('fpi_controller')
        gains = []
        for axis in AXES:
            values = {term: check_node_parameter(
                f'{term}_{axis}', self.declare_parameter(f'{term}_{axis}', getattr(PAPER_GAINS, term)).value)
                for term in ('kp', 'ki', 'alpha')}
            gains.append(AxisGains(**values))
        defaults = TrackerConfig()
        limit_defaults = WalkLimits()
        limits = WalkLimits(**{name: self.declare_parameter(name, getattr(limit_defaults, name)).value
                               for name in ('max_forward_mps', 'max_backward_mps', 'max_lateral_mps',
                                            'max_yaw_rate_rps')})
        self.config = TrackerConfig(
            rate_hz=self.declare_parameter('rate_hz', defaults.rate_hz).value,
            walking_speed_mps=self.declare_parameter('walking_speed_mps', defaults.walking_speed_mps).value,
            goal_tolerance_m=self.declare_parameter('goal_tolerance_m', defaults.goal_tolerance_m).value,
            memory_s=self.declare_parameter('memory_s', defaults.memory_s).value,
            max_lead_m=self.declare_parameter('max_lead_m', defaults.max_lead_m).value,
            max_heading_lag_rad=self.declare_parameter('max_heading_lag_rad', defaults.max_heading_lag_rad).value,
            gains=tuple(gains), limits=limits)
        timeout = self.declare_parameter('pose_timeout', 0.5).value
        if not (isinstance(timeout, (int, float)) and timeout > 0.0):
            raise ValueError(f'pose_timeout must be a number > 0 s, got {timeout!r}')
        self.pose_timeout = Duration(seconds=timeout)
        self.tracker = PathTracker(self.config)
        self.pose = None
        self.pose_stamp = None
        self.goal = None
        self.avoidance_path = None
        self.holding = None  # reason the robot holds still, or None
        self.awaiting_plan = False  # an obstacle alert was raised and its path has not arrived yet
        self.path_stamp = None  # stamp of the last path (the planner stamps it with its alert's stamp)
        self.cmd_publisher = self.create_publisher(Twist, '/cmd_vel', 10)
        self.error_publisher = self.create_publisher(TrackingError, '/fpi/error', 10)
        self.create_subscription(PoseWithCovarianceStamped, '/slam/pose', self.on_pose, 10)
        self.create_subscription(Path, '/foql/path', self.on_path, LATCHED)
        self.create_subscription(PoseStamped, '/goal_pose', self.on_goal, LATCHED)
        self.create_subscription(ObstacleAlert, '/foql/alert', self.on_alert, LATCHED)
        self.create_timer(1.0 / self.config.rate_hz, self.on_timer)

    def now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def on_pose(self, msg):
        pose = msg.pose.pose
        self.pose = np.array([pose.position.x, pose.position.y, yaw_of(pose.orientation)])
        stamp = rclpy.time.Time.from_msg(msg.header.stamp)
        if self.pose_stamp is not None and stamp < self.pose_stamp:
            self.get_logger().warn('pose time went backwards (simulator reset?): restarting the trajectory')
            self.restart_trajectory()
        self.pose_stamp = stamp
        if self.goal is not None and not self.tracker.has_path and self.holding is None:
            self.restart_trajectory()

    def on_goal(self, msg):
        if msg.header.frame_id not in ('', 'map'):
            self.get_logger().error(f'/goal_pose must be in frame "map", got "{msg.header.frame_id}": ignored')
            return
        self.goal = np.array([msg.pose.position.x, msg.pose.position.y])
        self.avoidance_path = None
        self.holding = None
        self.get_logger().info(f'new goal ({self.goal[0]:.2f}, {self.goal[1]:.2f})')
        self.restart_trajectory()

    def on_alert(self, msg):
        stamp = rclpy.time.Time.from_msg(msg.header.stamp)
        if msg.triggered and (self.path_stamp is None or stamp > self.path_stamp):
            self.awaiting_plan = True
            self.get_logger().info(f'obstacle alert (d_ro={msg.d_ro:.2f} m): standing until the plan arrives')

    def on_path(self, msg):
        self.awaiting_plan = False
        self.path_stamp = rclpy.time.Time.from_msg(msg.header.stamp)
        if msg.header.frame_id not in ('', 'map'):
            self.hold(f'/foql/path must be in frame "map", got "{msg.header.frame_id}"')
            return
        points = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses]).reshape(-1, 2)
        if len(points) == 0:
            self.hold('the planner sent an empty path (no safe path)')
            return
        self.avoidance_path = points
        self.holding = None
        self.get_logger().info(f'tracking an avoidance path of {len(points)} waypoints')
        self.restart_trajectory()

    def hold(self, reason):
        self.holding = reason
        self.tracker.clear()
        self.get_logger().warn(f'holding still: {reason}')

    def restart_trajectory(self):
        """Track the avoidance path (if any) then the straight line to the goal, from now."""
        if self.goal is None or self.pose is None:
            return
        try:
            if self.avoidance_path is not None:
                rest = straight_line_path(self.avoidance_path[-1], self.goal)
                points = np.vstack([self.avoidance_path, rest[1:]])
            else:
                points = straight_line_path(self.pose, self.goal)
            self.tracker.set_path(points, self.now_s())
        except ValueError as error:
            if np.hypot(*(self.goal - self.pose[:2])) <= self.config.goal_tolerance_m:
                self.tracker.clear()
                return
            self.hold(f'path rejected: {error}')

    def on_timer(self):
        stop = Twist()
        if self.pose is None:
            self.get_logger().info('waiting for /slam/pose', throttle_duration_sec=5.0)
            self.cmd_publisher.publish(stop)
            return
        age = self.get_clock().now() - self.pose_stamp
        if age > self.pose_timeout:
            self.get_logger().warn(f'/slam/pose is stale ({age.nanoseconds * 1e-9:.2f} s > '
                                   f'{self.pose_timeout.nanoseconds * 1e-9:.2f} s): zero velocity',
                                   throttle_duration_sec=2.0)
            self.cmd_publisher.publish(stop)
            return
        if not self.tracker.has_path or self.awaiting_plan:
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
        return msg


def main(args=None):
    rclpy.init(args=args)
    try:
        node = FpiControllerNode()
    except (ValueError, rclpy.exceptions.ParameterException) as error:
        print(f'fpi_controller: refusing to start: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
