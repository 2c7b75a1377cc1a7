"""ROS node `fastslam`: /odom + /scan -> /slam/pose, landmarks, markers, particles, map->odom.

Odometry is integrated lazily: each scan first predicts with the odometry
increment since the previous scan (Eq. 1; the filter scales the noise by the
travel, so one prediction per scan equals many small ones), then corrects with
the pole-like landmarks extracted from the scan. The odometry pose used is the
one at the scan's stamp (odometry.py): a scan that arrives before the /odom of
its instant waits for it, so a node that falls behind (a loaded machine, a fast
simulation) still places each scan where the robot was when it was taken. The
map frame's origin is the pose at start. An odometry stream that stops is
reported and the scan is used without predicting.

Every input may be wrong: a message in another frame, or stamped at or before
the last one used on its topic (a duplicate, a late one, a second publisher),
is dropped with a throttled warning (stamps.py); once a second the node warns
if a topic has more than one publisher. Only the node's clock jumping back by
more than reset_on_clock_jump_s (a simulator reset) resets the filter.
"""
import math
import signal
import sys
from dataclasses import dataclass

import numpy as np
import rclpy
from geometry_msgs.msg import Pose, PoseArray, PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import Landmark, LandmarkArray
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import Marker, MarkerArray

from nao_fastslam import parameters
from nao_fastslam.fastslam import FastSlam, FastSlamConfig
from nao_fastslam.geometry import (covariance_ellipse, map_to_odom, pose_covariance_6x6, quaternion_from_yaw,
                                   yaw_from_quaternion)
from nao_fastslam.odometry import OdometryPairing
from nao_fastslam.scan_landmarks import ScanLandmarkConfig, extract_landmarks
from nao_fastslam.stamps import StampOrder

ELLIPSE_SIGMA = 3.0
ODOM_HISTORY = 200  # /odom messages kept: 4 s at the simulator's 50 Hz
ODOM_QUEUE_DEPTH = 50  # 1 s at 50 Hz: a node that falls behind loses no /odom before its scans are paired
MAX_WAITING_SCANS = 20  # 2 s at 10 Hz: odometry that never catches up releases the oldest scan (odometry.py)
INPUT_TOPICS = ('/scan', '/odom')
PUBLISHER_CHECK_PERIOD_S = 1.0
SPIN_PERIOD_S = 0.1  # the longest a stop signal waits to be noticed [s, wall]
WARN_PERIOD_S = 5.0

_FILTER = FastSlamConfig()
_EXTRACTOR = ScanLandmarkConfig()
SPECS = [
    parameters.Spec('particles', _FILTER.particles, 'particles of the filter', low=1, high=100000),
    parameters.Spec('q', _FILTER.q, 'Eq. 1 motion noise, standard deviation per 0.1 m of travel', low=0.0, high=1.0),
    parameters.Spec('association_gate', _FILTER.association_gate, 'squared Mahalanobis distance within which an '
                    'observation may match a landmark (chi-square 2 dof 99 %: 9.21)', runtime=True,
                    low=0.01, high=1000.0),
    parameters.Spec('new_landmark_gate', _FILTER.new_landmark_gate, 'farther than this (squared Mahalanobis) from '
                    'every landmark, an observation starts a new one; >= association_gate', runtime=True,
                    low=0.01, high=1000.0),
    parameters.Spec('confirm_observations', _FILTER.confirm_observations, 'matches after which a landmark is '
                    'published and weighs the particles (a walking body is dropped before: static_radius_m)',
                    low=1, high=1000),
    parameters.Spec('static_radius_m', _FILTER.static_radius_m, 'a landmark observed farther than this from where '
                    'it was first seen is a moving body: dropped [m]', low=0.001, high=100.0),
    parameters.Spec('max_evidence', _FILTER.max_evidence, 'cap of the existence counter (table 13.3 tau): a landmark '
                    'in view but no longer seen is removed after at most this + 1 scans', low=1, high=100000),
    parameters.Spec('resample_threshold', _FILTER.resample_threshold, 'resample when the effective sample size is '
                    'below this fraction of the particles', low=0.0, high=1.0),
    parameters.Spec('sensor_max_range', _FILTER.sensor_max_range, 'the laser range_max [m]', low=0.1, high=100.0),
    parameters.Spec('sensor_fov_deg', math.degrees(_FILTER.sensor_fov), 'the laser field of view [deg]',
                    low=1.0, high=360.0),
    parameters.Spec('visibility_margin_m', _FILTER.visibility_margin_m, 'a landmark counts as missed only this far '
                    'inside the range, and where the beams reached to within this of it [m]', low=0.0, high=10.0),
    parameters.Spec('visibility_margin_rad', _FILTER.visibility_margin_rad, 'and this far inside the field of view, '
                    'judged on the beams this near its bearing [rad]', low=0.0, high=math.pi),
    parameters.Spec('seed', _FILTER.seed, 'seed of the motion noise and of resampling', low=0, high=2 ** 31 - 1),
    parameters.Spec('laser_x', 0.0, 'base_link -> laser offset, x [m]', low=-10.0, high=10.0),
    parameters.Spec('laser_y', 0.0, 'base_link -> laser offset, y [m]', low=-10.0, high=10.0),
    parameters.Spec('laser_yaw', 0.0, 'base_link -> laser offset, yaw [rad]', low=-math.pi, high=math.pi),
    parameters.Spec('laser_frame', 'laser', 'frame_id of the scans; a scan in another frame is dropped', runtime=True),
    parameters.Spec('odom_frame', 'odom', 'frame_id of /odom; odometry in another frame is dropped', runtime=True),
    parameters.Spec('odom_timeout', 0.5, '/odom older than the scan by more than this is stale: no prediction [s]',
                    runtime=True, low=0.001, high=60.0),
    parameters.Spec('reset_on_clock_jump_s', 1.0, 'the node clock jumping back by more than this (a simulator '
                    'reset) resets the filter; messages stamped this far ahead of the clock after such a jump are '
                    'dropped [s]', runtime=True, low=0.001, high=1e6),
    parameters.Spec('scan_jump_threshold_m', _EXTRACTOR.jump_threshold_m, 'range jump between neighbouring beams '
                    'that separates clusters; keep above 4x the range noise [m]', runtime=True, low=0.001, high=10.0),
    parameters.Spec('scan_min_beams', _EXTRACTOR.min_beams, 'beams a landmark cluster has at least', runtime=True,
                    low=1, high=10000),
    parameters.Spec('scan_min_width_m', _EXTRACTOR.min_width_m, 'least extent of a landmark cluster [m]',
                    runtime=True, low=0.0, high=10.0),
    parameters.Spec('scan_max_width_m', _EXTRACTOR.max_width_m, 'largest extent of a landmark cluster, depth '
                    'included [m]', runtime=True, low=0.001, high=10.0),
    parameters.Spec('scan_max_concavity_m', _EXTRACTOR.max_concavity_m, 'the middle of a landmark cluster may lie '
                    'this far behind the chord of its ends (an inside corner is not a pole) [m]', runtime=True,
                    low=0.001, high=10.0),
    parameters.Spec('scan_range_std', _EXTRACTOR.range_std, 'standard deviation of a landmark centre range [m]',
                    runtime=True, low=1e-6, high=10.0),
    parameters.Spec('scan_bearing_std', _EXTRACTOR.bearing_std, 'standard deviation of a landmark centre bearing '
                    '[rad]', runtime=True, low=1e-6, high=math.pi),
    parameters.Spec('scan_face_range_std', _EXTRACTOR.face_range_std, 'standard deviation of the centre range of a '
                    'box seen face-on, whose depth the scan does not show [m]', runtime=True, low=1e-6, high=10.0),
    parameters.Spec('scan_landmark_radius_m', -1.0, 'radius of every landmark [m]; < 0: estimated from each '
                    "cluster's width", runtime=True, low=-1.0, high=10.0),
]


@dataclass(frozen=True)
class Settings:
    """Everything the node's parameters set, validated as a whole (at start and on every change)."""
    filter: FastSlamConfig
    extractor: ScanLandmarkConfig
    laser_frame: str
    odom_frame: str
    odom_timeout: Duration
    reset_on_clock_jump: Duration

    @classmethod
    def from_values(cls, values):
        for name in ('laser_frame', 'odom_frame'):
            if not values[name].strip():
                raise ValueError(f'{name} must be a frame name, got {values[name]!r}')
        filter_config = FastSlamConfig(
            **{name: values[name] for name in ('particles', 'q', 'association_gate', 'new_landmark_gate',
                                               'confirm_observations', 'static_radius_m', 'max_evidence',
                                               'resample_threshold',
                                               'sensor_max_range', 'visibility_margin_m', 'visibility_margin_rad',
                                               'seed')},
            sensor_fov=math.radians(values['sensor_fov_deg']),
            laser_offset=(values['laser_x'], values['laser_y'], values['laser_yaw']))
        radius = values['scan_landmark_radius_m']
        try:
            extractor = ScanLandmarkConfig(
                **{name: values[f'scan_{name}'] for name in ('jump_threshold_m', 'min_beams', 'min_width_m',
                                                             'max_width_m', 'max_concavity_m', 'range_std',
                                                             'bearing_std', 'face_range_std')},
                landmark_radius_m=None if radius < 0.0 else radius)
        except ValueError as error:
            raise ValueError(f'scan_{error}') from None
        return cls(filter=filter_config, extractor=extractor, laser_frame=values['laser_frame'],
                   odom_frame=values['odom_frame'], odom_timeout=Duration(seconds=values['odom_timeout']),
                   reset_on_clock_jump=Duration(seconds=values['reset_on_clock_jump_s']))


def set_pose(pose, x, y, yaw):
    pose.position.x, pose.position.y = float(x), float(y)
    _, _, pose.orientation.z, pose.orientation.w = quaternion_from_yaw(yaw)
    return pose


class FastSlamNode(Node):
    def __init__(self):
        super().__init__('fastslam')
        self.settings = Settings.from_values(parameters.declare(self, SPECS))
        self.filter = FastSlam(self.settings.filter)
        self.stamps = StampOrder(self.settings.reset_on_clock_jump.nanoseconds)
        self.jump_handle = self.watch_clock(self.settings.reset_on_clock_jump)
        parameters.watch(self, SPECS, Settings.from_values, self.apply_settings)
        self.pairing = OdometryPairing(ODOM_HISTORY, self.settings.odom_timeout.nanoseconds, MAX_WAITING_SCANS)
        self.odom_pose = None        # the /odom pose paired with the latest scan (x, y, yaw)
        self.predicted_odom = None   # the /odom pose the filter has been predicted up to
        self.crowded_topics = {}     # input topic -> its publishing nodes, when more than one
        self.pose_publisher = self.create_publisher(PoseWithCovarianceStamped, '/slam/pose', 10)
        self.landmark_publisher = self.create_publisher(LandmarkArray, '/slam/landmarks', 10)
        self.marker_publisher = self.create_publisher(MarkerArray, '/slam/landmark_markers', 10)
        self.particle_publisher = self.create_publisher(PoseArray, '/slam/particles', 10)
        self.correction_publisher = self.create_publisher(PoseStamped, '/slam/map_to_odom', 10)
        self.create_subscription(Odometry, '/odom', self.on_odom, ODOM_QUEUE_DEPTH)
        self.create_subscription(LaserScan, '/scan', self.on_scan, qos_profile_sensor_data)
        # Wall time: the check must go on when /clock stops (a second simulator is exactly when it matters).
        self.create_timer(PUBLISHER_CHECK_PERIOD_S, self.check_publishers,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'{self.filter.config.particles} particles, q={self.filter.config.q}')

    def watch_clock(self, threshold):
        """Register the reset on a jump back of the node clock by more than threshold (ROS time, i.e. /clock)."""
        return self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-threshold.nanoseconds),
                          on_clock_change=False),
            post_callback=self.on_clock_jump)

    def apply_settings(self, settings, changed):
        self.filter.reconfigure(settings.filter)
        if settings.reset_on_clock_jump != self.settings.reset_on_clock_jump:
            self.jump_handle.unregister()
            self.jump_handle = self.watch_clock(settings.reset_on_clock_jump)
            self.stamps.max_lead_ns = settings.reset_on_clock_jump.nanoseconds
        self.pairing.timeout_ns = settings.odom_timeout.nanoseconds
        self.settings = settings
        self.get_logger().info(f'parameters changed ({", ".join(changed)}): in force from the next message')

    def on_clock_jump(self, jump):
        self.get_logger().warn(f'the clock jumped back by {-jump.delta.nanoseconds * 1e-9:.3f} s (more than '
                               f'reset_on_clock_jump_s): resetting FastSLAM to the start pose')
        self.filter.reset()
        self.predicted_odom = None
        self.odom_pose = None
        self.pairing.clear()
        self.stamps.restart()

    def admit(self, topic, header):
        """None if the message is used (its stamp recorded), else why it is dropped."""
        return self.stamps.admit(topic, Time.from_msg(header.stamp).nanoseconds,
                                 self.get_clock().now().nanoseconds)

    def check_publishers(self):
        """Warn when a topic gets a second publisher (naming the nodes), and again every so often while it lasts."""
        crowded = {}
        for topic in INPUT_TOPICS:
            if self.count_publishers(topic) > 1:
                crowded[topic] = sorted(f'{info.node_namespace.rstrip("/")}/{info.node_name}'
                                        for info in self.get_publishers_info_by_topic(topic))
        text = '; '.join(f'{topic} from {", ".join(nodes)}' for topic, nodes in crowded.items())
        if crowded and crowded != self.crowded_topics:
            self.get_logger().warn(f'more than one publisher: {text}; out-of-order stamps are dropped')
        elif crowded:
            self.get_logger().warn(f'still more than one publisher: {text}', throttle_duration_sec=30.0)
        self.crowded_topics = crowded

    def on_odom(self, msg):
        if msg.header.frame_id != self.settings.odom_frame:
            self.get_logger().warn(f'/odom in frame {msg.header.frame_id!r}, not {self.settings.odom_frame!r}: '
                                   f'dropped', throttle_duration_sec=WARN_PERIOD_S)
            return
        pose = msg.pose.pose
        odom_pose = np.array([pose.position.x, pose.position.y,
                              yaw_from_quaternion(pose.orientation.x, pose.orientation.y, pose.orientation.z,
                                                  pose.orientation.w)])
        if not np.all(np.isfinite(odom_pose)):
            self.get_logger().warn(f'/odom with a non-finite pose {odom_pose.tolist()} skipped',
                                   throttle_duration_sec=WARN_PERIOD_S)
            return
        dropped = self.admit('/odom', msg.header)
        if dropped:
            self.get_logger().warn(dropped, throttle_duration_sec=WARN_PERIOD_S)
            return
        for paired in self.pairing.odometry(Time.from_msg(msg.header.stamp).nanoseconds, odom_pose):
            self.use_scan(paired)

    def on_scan(self, msg):
        if msg.header.frame_id != self.settings.laser_frame:
            self.get_logger().warn(f'/scan in frame {msg.header.frame_id!r}, not {self.settings.laser_frame!r}: '
                                   f'dropped', throttle_duration_sec=WARN_PERIOD_S)
            return
        try:
            observations = extract_landmarks(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min,
                                             msg.range_max, self.settings.extractor)
        except ValueError as error:
            self.get_logger().warn(f'scan rejected: {error}', throttle_duration_sec=WARN_PERIOD_S)
            return
        dropped = self.admit('/scan', msg.header)
        if dropped:
            self.get_logger().warn(dropped, throttle_duration_sec=WARN_PERIOD_S)
            return
        for paired in self.pairing.scan(Time.from_msg(msg.header.stamp).nanoseconds, observations):
            self.use_scan(paired)

    def use_scan(self, paired):
        """Predict to the odometry at the scan's stamp (unless there is none or it is stale), correct, publish."""
        if paired.odom_pose is None:
            self.get_logger().warn('no /odom yet: scan used without prediction', throttle_duration_sec=WARN_PERIOD_S)
        elif paired.stamp_ns - paired.odom_stamp_ns > self.settings.odom_timeout.nanoseconds:
            self.get_logger().warn(
                f'/odom is stale ({(paired.stamp_ns - paired.odom_stamp_ns) * 1e-9:.2f} s older than the scan): '
                f'no prediction', throttle_duration_sec=WARN_PERIOD_S)
        else:
            self.odom_pose = paired.odom_pose
            if self.predicted_odom is not None:
                self.filter.predict_from_odom(self.predicted_odom, self.odom_pose)
            self.predicted_odom = self.odom_pose
        if not self.filter.update(*paired.scan):
            self.get_logger().warn('non-finite landmark observations skipped', throttle_duration_sec=WARN_PERIOD_S)
        self.publish(Time(nanoseconds=paired.stamp_ns).to_msg())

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
    """Spin the node until SIGINT/SIGTERM (exit 0); exit code 2 if its parameters are refused.

    The signal is only recorded: rclpy's own handlers shut the context down
    inside the signal, under a callback (exit 1, a traceback); and the node is
    destroyed before rclpy shuts down, so that Fast DDS removes its shared
    memory.
    """
    received = []
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda number, _frame: received.append(number))
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = FastSlamNode()
    except (ValueError, rclpy.exceptions.ParameterException) as error:
        print(f'fastslam: refusing to start: {error}', file=sys.stderr)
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
