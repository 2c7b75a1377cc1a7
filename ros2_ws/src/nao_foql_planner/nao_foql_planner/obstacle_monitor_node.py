"""ROS node `obstacle_monitor`: /scan + /slam/pose -> /foql/alert (see obstacle_monitor.py)."""
import math
import sys

import rclpy
from geometry_msgs.msg import Point, PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import ObstacleAlert
from nav_msgs.msg import Path
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import LaserScan

from nao_foql_planner.obstacle_monitor import MonitorConfig, ObstacleMonitor, scan_points_in_base
from nao_foql_planner.ros_main import run_node

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
PATH_END_TOLERANCE_M = 0.15


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class ObstacleMonitorNode(Node):
    def __init__(self):
        super().__init__('obstacle_monitor')
        defaults = MonitorConfig()
        values = {name: self.declare_parameter(name, getattr(defaults, name)).value
                  for name in ('trigger_distance', 'safe_distance', 'min_beams', 'perception_radius',
                               'same_obstacle_radius', 'path_clearance', 'laser_x', 'laser_y', 'laser_yaw')}
        values['sector_half_angle'] = math.radians(
            self.declare_parameter('sector_half_angle_deg', math.degrees(defaults.sector_half_angle)).value)
        self.pose_timeout = Duration(seconds=self.declare_parameter('pose_timeout', 0.5).value)
        self.monitor = ObstacleMonitor(MonitorConfig(**values))
        self.pose = None
        self.pose_stamp = None
        self.path_end = None
        self.goal = None
        # Latched: an alert is a one-off event, and a planner or controller that joins late (or
        # whose discovery finished after it was raised) must still see it. Its stamp tells them
        # whether the current path already answers it.
        self.publisher = self.create_publisher(ObstacleAlert, '/foql/alert', LATCHED)
        self.create_subscription(LaserScan, '/scan', self.on_scan, qos_profile_sensor_data)
        self.create_subscription(PoseWithCovarianceStamped, '/slam/pose', self.on_pose, 10)
        self.create_subscription(Path, '/foql/path', self.on_path, LATCHED)
        self.create_subscription(PoseStamped, '/goal_pose', self.on_goal, LATCHED)

    def on_pose(self, msg):
        pose = msg.pose.pose
        self.pose = (pose.position.x, pose.position.y, yaw_of(pose.orientation))
        self.pose_stamp = rclpy.time.Time.from_msg(msg.header.stamp)
        if self.path_end is not None and math.dist(self.pose[:2], self.path_end) <= PATH_END_TOLERANCE_M:
            self.monitor.finish_avoiding()
            self.path_end = None
            self.get_logger().info('avoidance path finished: obstacles ahead may trigger again')

    def on_goal(self, msg):
        self.goal = (msg.pose.position.x, msg.pose.position.y)

    def on_path(self, msg):
        if msg.poses:
            end = msg.poses[-1].pose.position
            self.path_end = (end.x, end.y)
            self.monitor.start_avoiding([[p.pose.position.x, p.pose.position.y] for p in msg.poses])

    def on_scan(self, msg):
        if self.pose is None:
            self.get_logger().warn('no /slam/pose yet: scan ignored', throttle_duration_sec=5.0)
            return
        scan_time = rclpy.time.Time.from_msg(msg.header.stamp)
        if scan_time - self.pose_stamp > self.pose_timeout:
            self.get_logger().warn(
                f'/slam/pose is {(scan_time - self.pose_stamp).nanoseconds * 1e-9:.2f} s older than the scan: '
                f'scan ignored', throttle_duration_sec=5.0)
            return
        points = scan_points_in_base(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min,
                                     msg.range_max, self.monitor.config)
        alert = self.monitor.update(points, self.pose, self.goal)
        if alert is None:
            return
        out = ObstacleAlert()
        out.header.stamp = msg.header.stamp
        out.header.frame_id = 'map'
        out.d_ro = alert.d_ro
        out.triggered = True
        out.beams_in_range = alert.beams_in_range
        out.robot_pose.position.x, out.robot_pose.position.y = self.pose[0], self.pose[1]
        out.robot_pose.orientation.z = math.sin(self.pose[2] / 2.0)
        out.robot_pose.orientation.w = math.cos(self.pose[2] / 2.0)
        out.obstacle_points = [Point(x=float(x), y=float(y)) for x, y in alert.obstacle_points]
        self.publisher.publish(out)
        self.get_logger().info(f'obstacle alert: d_ro={alert.d_ro:.3f} m at ({self.pose[0]:.2f}, '
                               f'{self.pose[1]:.2f}), {len(out.obstacle_points)} obstacle points')


def main(args=None):
    return run_node(ObstacleMonitorNode, 'obstacle_monitor', args)


if __name__ == '__main__':
    sys.exit(main())
