"""ROS node `nao_bridge`: a real NAO over NAOqi in place of `nao_sim`, with the same topics.

Subscribes /cmd_vel; publishes /odom (odom -> base_link), /joint_states,
/scan (frame `laser`, sensor-data QoS, the simulator's beam geometry) and,
as naoqi_driver names them, sonar/left and sonar/right. It runs on wall time:
there is no /clock and no /sim/* topic. The NAOqi side (connection, start-up,
watchdog, reconnection, shutdown) is naoqi_link.RobotLink; this node only
declares the parameters and turns the link's samples into messages.

Exit codes: 2 for a bad parameter, 1 when the robot is unreachable or refuses
the start-up (or the link fails), 0 after a normal shutdown.
"""
from dataclasses import fields
import math
import sys

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState, LaserScan, Range

from nao_foql_sim.laser import LaserSpec
from nao_foql_sim.naoqi_client import ConnectionSettings, NaoqiError
from nao_foql_sim.naoqi_link import LinkConfig, RobotLink, check_positive
from nao_foql_sim.walker import WalkLimits

SONAR_FRAMES = ('LSonar_frame', 'RSonar_frame')
SONAR_MIN_RANGE_M, SONAR_MAX_RANGE_M, SONAR_FIELD_OF_VIEW_RAD = 0.25, 2.55, 0.523598776
"""NAO's sonars as naoqi_driver describes them (src/converters/sonar.cpp)."""

LIMIT_PARAMETERS = {'max_forward_mps': 'max_forward', 'max_backward_mps': 'max_backward',
                    'max_lateral_mps': 'max_sideways', 'max_yaw_rate_rps': 'max_turn'}
"""The controller's names for NAO's walking limits -> walker.WalkLimits fields."""


class LinkFailed(RuntimeError):
    """The link thread ended on an unexpected error (it stopped the walk first)."""


def field_default(cls, name: str):
    """The default of a dataclass field: the parameter defaults live in the dataclasses, not here."""
    return next(item.default for item in fields(cls) if item.name == name)


class NaoBridgeNode(Node):
    def __init__(self):
        super().__init__('nao_bridge')
        if self.get_parameter('use_sim_time').value:
            raise ValueError('use_sim_time must be false: nao_bridge runs a real robot on wall time (no /clock)')
        declare = self._declare
        connection = ConnectionSettings(
            ip=declare('nao_ip', ''), port=declare('nao_port', field_default(ConnectionSettings, 'port')),
            user=declare('nao_user', ''), password=declare('nao_password', ''),
            **{name: declare(name, field_default(ConnectionSettings, name))
               for name in ('connect_timeout_s', 'call_timeout_s', 'motion_timeout_s')})
        limits = WalkLimits(**{field: check_positive(name, declare(name, field_default(WalkLimits, field)))
                               for name, field in LIMIT_PARAMETERS.items()})
        laser = LaserSpec(rate_hz=check_positive('scan_rate_hz', declare('scan_rate_hz',
                                                                         field_default(LaserSpec, 'rate_hz'))))
        names = ('command_timeout_s', 'odom_rate_hz', 'joint_states_rate_hz', 'sonar_rate_hz', 'scan_source',
                 'publish_sonar', 'wake_up_on_start', 'start_posture', 'posture_speed', 'max_step_gait',
                 'odom_use_sensors', 'shutdown_posture', 'rest_on_shutdown', 'reconnect_initial_s', 'reconnect_max_s')
        self.config = LinkConfig(connection=connection, limits=limits, laser=laser,
                                 **{name: declare(name, field_default(LinkConfig, name)) for name in names})
        self.link = RobotLink(self.config, self)

        self.odom_publisher = self.create_publisher(Odometry, '/odom', 10)
        self.joint_publisher = self.create_publisher(JointState, '/joint_states', 10)
        self.scan_publisher = (self.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
                               if self.config.scan_source == 'laser_head' else None)
        self.sonar_publishers = ([self.create_publisher(Range, topic, 10) for topic in ('sonar/left', 'sonar/right')]
                                 if self.config.publish_sonar else [])
        self.create_subscription(Twist, '/cmd_vel', self.on_cmd_vel, 10)
        self.create_timer(1.0, self.check_link)

    def _declare(self, name, default):
        return self.declare_parameter(name, default).value

    # ROS -> robot
    def on_cmd_vel(self, msg):
        try:
            self.link.command(msg.linear.x, msg.linear.y, msg.angular.z)
        except ValueError as error:
            self.get_logger().warn(f'/cmd_vel ignored: {error}', throttle_duration_sec=2.0)

    def check_link(self):
        if self.link.failure is not None:
            raise LinkFailed(f'the NAOqi link failed: {self.link.failure!r}')

    # robot -> ROS (called from the link thread)
    def _publish(self, publisher, msg):
        try:
            publisher.publish(msg)
        except Exception:
            if self.context.ok():
                raise  # a real error; during Ctrl-C the context is shut down under the link thread

    def _stamp(self):
        return self.get_clock().now().to_msg()

    def odometry(self, pose, twist):
        msg = Odometry()
        msg.header.stamp = self._stamp()
        msg.header.frame_id = 'odom'
        msg.child_frame_id = 'base_link'
        x, y, yaw = pose
        msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
        msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.angular.z = twist
        self._publish(self.odom_publisher, msg)

    def joint_state(self, names, positions):
        msg = JointState()
        msg.header.stamp = self._stamp()
        msg.name = list(names)
        msg.position = [float(value) for value in positions]
        self._publish(self.joint_publisher, msg)

    def scan(self, ranges):
        spec = self.config.laser
        msg = LaserScan()
        msg.header.stamp = self._stamp()
        msg.header.frame_id = 'laser'
        msg.angle_min, msg.angle_max, msg.angle_increment = spec.angle_min, spec.angle_max, spec.angle_increment
        msg.scan_time = spec.scan_period
        msg.range_min, msg.range_max = spec.range_min, spec.range_max
        msg.ranges = ranges.astype(float).tolist()
        self._publish(self.scan_publisher, msg)

    def sonar(self, left, right):
        stamp = self._stamp()
        for publisher, frame, value in zip(self.sonar_publishers, SONAR_FRAMES, (left, right)):
            msg = Range()
            msg.header.stamp = stamp
            msg.header.frame_id = frame
            msg.radiation_type = Range.ULTRASOUND
            msg.field_of_view = SONAR_FIELD_OF_VIEW_RAD
            msg.min_range, msg.max_range = SONAR_MIN_RANGE_M, SONAR_MAX_RANGE_M
            msg.range = float(value)
            self._publish(publisher, msg)

    def log(self, level, message):
        if not self.context.ok():   # after Ctrl-C /rosout is gone, the console is not
            print(f'[{level.upper()}] [nao_bridge]: {message}', file=sys.stderr, flush=True)
            return
        # One call site per severity: rclpy refuses a call site whose severity changes.
        logger = self.get_logger()
        if level == 'error':
            logger.error(message)
        elif level == 'warn':
            logger.warning(message)
        else:
            logger.info(message)


def main(args=None):
    rclpy.init(args=args)
    try:
        node = NaoBridgeNode()
    except (ValueError, ParameterException) as error:
        print(f'nao_bridge: refusing to start: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    settings = node.config.connection
    node.get_logger().info(f'connecting to NAOqi at {settings.url} (timeout {settings.connect_timeout_s:g} s)')
    try:
        node.link.connect()
    except NaoqiError as error:
        node.get_logger().error(f'cannot start: {error}')
        node.destroy_node()
        rclpy.try_shutdown()
        return 1
    node.link.start()
    exit_code = 0
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except LinkFailed as error:
        node.get_logger().fatal(str(error))
        exit_code = 1
    finally:
        node.link.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return exit_code


if __name__ == '__main__':
    sys.exit(main())
