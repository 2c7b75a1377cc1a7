"""ROS node `fastslam`: /odom + /scan -> /slam/pose, landmarks, markers, particles, map->odom.

Odometry is integrated lazily: each scan first predicts with the odometry
increment since the previous scan (Eq. 1; the filter scales the noise by the
travel, so one prediction per scan equals many small ones), then corrects with
the pole-like landmarks extracted from the scan. The odometry pose used is the
one stamped at (or just before) the scan, from a short history, so a node that
falls behind the scans (a loaded machine, a fast simulation) still pairs each
scan with where the robot was when it was taken. The map frame's origin is the
pose at start. Time going backwards (a simulator reset) resets the filter; an
odometry stream that stops is reported and the scan is used without predicting.
"""
import collections
import math
import sys

import numpy as np
import rclpy
from geometry_msgs.msg import Pose, PoseArray, PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import Landmark, LandmarkArray
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import Marker, MarkerArray

from nao_fastslam.fastslam import FastSlam, FastSlamConfig
from nao_fastslam.geometry import (covariance_ellipse, map_to_odom, pose_covariance_6x6, quaternion_from_yaw,
                                   yaw_from_quaternion)
from nao_fastslam.scan_landmarks import ScanLandmarkConfig, extract_landmarks

FILTER_PARAMETERS = ('particles', 'q', 'range_std', 'bearing_std', 'association_gate', 'new_landmark_gate',
                     'confirm_observations', 'provisional_miss_limit', 'resample_threshold', 'sensor_max_range',
                     'visibility_margin_m', 'visibility_margin_rad', 'seed')
EXTRACTOR_PARAMETERS = ('jump_threshold_m', 'min_beams', 'min_width_m', 'max_width_m', 'range_std', 'bearing_std')
ELLIPSE_SIGMA = 3.0
ODOM_HISTORY = 200  # /odom messages kept: 4 s at the simulator's 50 Hz


def set_pose(pose, x, y, yaw):
    pose.position.x, pose.position.y = float(x), float(y)
    _, _, pose.orientation.z, pose.orientation.w = quaternion_from_yaw(yaw)
    return pose


class FastSlamNode(Node):
    def __init__(self):
        super().__init__('fastslam')
        filter_defaults = FastSlamConfig()
        values = {name: self.declare_parameter(name, getattr(filter_defaults, name)).value
                  for name in FILTER_PARAMETERS}
        values['laser_offset'] = tuple(self.declare_parameter(name, 0.0).value
                                       for name in ('laser_x', 'laser_y', 'laser_yaw'))
        values['sensor_fov'] = math.radians(
            self.declare_parameter('sensor_fov_deg', math.degrees(filter_defaults.sensor_fov)).value)
        self.filter = FastSlam(FastSlamConfig(**values))
        extractor_defaults = ScanLandmarkConfig()
        extractor = {name: self.declare_parameter(f'scan_{name}', getattr(extractor_defaults, name)).value
                     for name in EXTRACTOR_PARAMETERS}
        radius = self.declare_parameter('scan_landmark_radius_m', -1.0).value
        extractor['landmark_radius_m'] = None if radius < 0.0 else radius
        self.extractor = ScanLandmarkConfig(**extractor)
        timeout = self.declare_parameter('odom_timeout', 0.5).value
        if not (isinstance(timeout, (int, float)) and timeout > 0.0):
            raise ValueError(f'odom_timeout must be a number > 0 s, got {timeout!r}')
        self.odom_timeout = Duration(seconds=timeout)
        self.odom_history = collections.deque(maxlen=ODOM_HISTORY)  # (stamp, pose) of recent /odom
        self.odom_pose = None        # the /odom pose paired with the latest scan (x, y, yaw)
        self.predicted_odom = None   # the /odom pose the filter has been predicted up to
        self.last_scan_stamp = None
        self.pose_publisher = self.create_publisher(PoseWithCovarianceStamped, '/slam/pose', 10)
        self.landmark_publisher = self.create_publisher(LandmarkArray, '/slam/landmarks', 10)
        self.marker_publisher = self.create_publisher(MarkerArray, '/slam/landmark_markers', 10)
        self.particle_publisher = self.create_publisher(PoseArray, '/slam/particles', 10)
        self.correction_publisher = self.create_publisher(PoseStamped, '/slam/map_to_odom', 10)
        self.create_subscription(Odometry, '/odom', self.on_odom, 10)
        self.create_subscription(LaserScan, '/scan', self.on_scan, qos_profile_sensor_data)
        self.get_logger().info(f'{self.filter.config.particles} particles, q={self.filter.config.q}')

    def reset_filter(self, why):
        self.get_logger().warn(f'{why}: resetting FastSLAM to the start pose')
        self.filter.reset()
        self.predicted_odom = None
        self.odom_pose = None
        self.odom_history.clear()
        self.last_scan_stamp = None

    def on_odom(self, msg):
        stamp = Time.from_msg(msg.header.stamp)
        if self.odom_history and stamp < self.odom_history[-1][0]:
            self.reset_filter('/odom time went backwards')
        pose = msg.pose.pose
        odom_pose = np.array([pose.position.x, pose.position.y,
                              yaw_from_quaternion(pose.orientation.x, pose.orientation.y, pose.orientation.z,
                                                  pose.orientation.w)])
        if not np.all(np.isfinite(odom_pose)):
            self.get_logger().warn(f'/odom with a non-finite pose {odom_pose.tolist()} skipped',
                                   throttle_duration_sec=5.0)
            return
        self.odom_history.append((stamp, odom_pose))

    def odom_at(self, stamp):
        """(stamp, pose) of the latest /odom not after stamp (else the oldest kept), or None."""
        if not self.odom_history:
            return None
        earlier = [entry for entry in self.odom_history if entry[0] <= stamp]
        return earlier[-1] if earlier else self.odom_history[0]

    def on_scan(self, msg):
        stamp = Time.from_msg(msg.header.stamp)
        if self.last_scan_stamp is not None and stamp < self.last_scan_stamp:
            self.reset_filter('/scan time went backwards')
        self.last_scan_stamp = stamp
        paired = self.odom_at(stamp)
        if paired is None:
            self.get_logger().warn('no /odom yet: scan used without prediction', throttle_duration_sec=5.0)
        elif stamp - paired[0] > self.odom_timeout:
            self.get_logger().warn(
                f'/odom is stale ({(stamp - paired[0]).nanoseconds * 1e-9:.2f} s older than the scan): '
                f'no prediction', throttle_duration_sec=5.0)
        else:
            self.odom_pose = paired[1]
            if self.predicted_odom is not None:
                self.filter.predict_from_odom(self.predicted_odom, self.odom_pose)
            self.predicted_odom = self.odom_pose
        try:
            observations = extract_landmarks(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min,
                                              msg.range_max, self.extractor)
        except ValueError as error:
            self.get_logger().warn(f'scan rejected: {error}', throttle_duration_sec=5.0)
            return
        if not self.filter.update(*observations):
            self.get_logger().warn('non-finite landmark observations skipped', throttle_duration_sec=5.0)
        self.publish(msg.header.stamp)

    def publish(self, stamp):
        mean, covariance = self.filter.estimate()
        pose = PoseWithCovarianceStamped()
        pose.header.stamp = stamp
        pose.header.frame_id = 'map'
        set_pose(pose.pose.pose, *mean)
        pose.pose.covariance = pose_covariance_6x6(covariance).tolist()
        self.pose_publisher.publish(pose)
        if self.odom_pose is not None:
            correction = PoseStamped()
            correction.header = pose.header
            set_pose(correction.pose, *map_to_odom(mean, self.odom_pose))
            self.correction_publisher.publish(correction)
        particles = PoseArray()
        particles.header = pose.header
        particles.poses = [set_pose(Pose(), *p) for p in self.filter.particles()]
        self.particle_publisher.publish(particles)
        landmarks = self.filter.landmarks()
        array = LandmarkArray()
        array.header = pose.header
        array.landmarks = [Landmark(id=lm.id, observations=lm.observations,
                                    covariance=lm.covariance.reshape(4).tolist()) for lm in landmarks]
        for message, lm in zip(array.landmarks, landmarks):
            message.position.x, message.position.y = float(lm.position[0]), float(lm.position[1])
        self.landmark_publisher.publish(array)
        self.marker_publisher.publish(self.markers(landmarks, pose.header))

    def markers(self, landmarks, header):
        """A sphere per landmark and a flat cylinder for its 3-sigma covariance ellipse."""
        markers = MarkerArray(markers=[Marker(action=Marker.DELETEALL)])
        for lm in landmarks:
            major, minor, angle = covariance_ellipse(lm.covariance, ELLIPSE_SIGMA)
            for kind, namespace, scale, colour in (
                    (Marker.SPHERE, 'landmarks', (0.06, 0.06, 0.06), (0.8, 0.1, 0.8, 1.0)),
                    (Marker.CYLINDER, 'covariance', (max(2 * major, 1e-3), max(2 * minor, 1e-3), 0.01),
                     (0.8, 0.1, 0.8, 0.4))):
                marker = Marker(type=kind, action=Marker.ADD, ns=namespace, id=lm.id)
                marker.header = header
                set_pose(marker.pose, lm.position[0], lm.position[1], angle)
                marker.scale.x, marker.scale.y, marker.scale.z = scale
                marker.color.r, marker.color.g, marker.color.b, marker.color.a = colour
                markers.markers.append(marker)
        return markers


def main(args=None):
    rclpy.init(args=args)
    try:
        node = FastSlamNode()
    except (ValueError, rclpy.exceptions.ParameterException) as error:
        print(f'fastslam: refusing to start: {error}', file=sys.stderr)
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
