"""ROS node `nao_bridge`: a real NAO over NAOqi in place of `nao_sim`, with the same topics.

Subscribes /cmd_vel; publishes /odom (odom -> base_link), /joint_states,
/scan (frame `laser`, sensor-data QoS, the simulator's beam geometry) and,
as naoqi_driver names them, sonar/left and sonar/right; serves /nao/wake_up
(std_srvs/Trigger), the one way to wake a robot that is resting. It runs on
wall time: there is no /clock and no /sim/* topic. Every message is stamped
with the moment the robot read it (the link's estimate), not its arrival.
The NAOqi side (connection, start-up, watchdog, faults, reconnection,
shutdown) is naoqi_link.RobotLink; this node only declares the parameters and
turns the link's samples into messages.

Exit codes: 2 for a bad parameter, 1 when the robot is unreachable or refuses
the start-up (or the link fails), 0 after a normal shutdown.
"""
from dataclasses import fields
import math
import os
import sys

import rclpy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState, LaserScan, Range
from std_srvs.srv import Trigger

from nao_foql_sim.laser import LaserSpec
from nao_foql_sim.naoqi_client import ConnectionSettings, NaoqiError
from nao_foql_sim.naoqi_laser import MISSING_BEAM_VALUES
from nao_foql_sim.naoqi_link import SCAN_SOURCES, LinkConfig, RobotLink, check_positive
from nao_foql_sim.parameters import Spec, declare, watch
from nao_foql_sim.robot_description import publish_robot_description
from nao_foql_sim.stop_signals import StopSignals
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


LIMIT_DEFAULTS = WalkLimits()
PARAMETERS = (
    Spec('nao_ip', '', "the robot's address (IP or host name); required"),
    Spec('nao_port', field_default(ConnectionSettings, 'port'), 'NAOqi port (NAOqi 2.9 with credentials: 9503)',
         low=1, high=65535),
    Spec('nao_user', '', 'NAOqi 2.9 login; empty = plain tcp, no login'),
    Spec('nao_password', '', 'NAOqi 2.9 password (needs nao_user)'),
    Spec('connect_timeout_s', field_default(ConnectionSettings, 'connect_timeout_s'),
         'an unreachable robot is reported within this time (> 0)', low=0.0, high=600.0),
    Spec('call_timeout_s', field_default(ConnectionSettings, 'call_timeout_s'),
         'a query or move() unanswered this long means the link is lost (> 0)', low=0.0, high=600.0),
    Spec('motion_timeout_s', field_default(ConnectionSettings, 'motion_timeout_s'),
         'how long wakeUp, goToPosture, stopMove and rest may take (> 0)', low=0.0, high=600.0),
    Spec('reconnect_initial_s', field_default(LinkConfig, 'reconnect_initial_s'),
         'back-off after a lost link, doubling up to reconnect_max_s (> 0)', low=0.0, high=600.0),
    Spec('reconnect_max_s', field_default(LinkConfig, 'reconnect_max_s'),
         'longest back-off between reconnection attempts (>= reconnect_initial_s)', low=0.0, high=3600.0),
    Spec('wake_up_on_start', field_default(LinkConfig, 'wake_up_on_start'),
         'ALMotion.wakeUp at start, then start_posture and moveInit'),
    Spec('start_posture', field_default(LinkConfig, 'start_posture'),
         'ALRobotPosture name taken at start (Stand, StandInit, Crouch, ...); "" = none'),
    Spec('posture_speed', field_default(LinkConfig, 'posture_speed'),
         'fraction of the maximum joint speed for postures, in (0, 1]', low=0.0, high=1.0),
    Spec('shutdown_posture', field_default(LinkConfig, 'shutdown_posture'),
         'posture taken after the stop at shutdown, e.g. Crouch; "" = stay standing', runtime=True),
    Spec('rest_on_shutdown', field_default(LinkConfig, 'rest_on_shutdown'),
         'ALMotion.rest (crouch, motors off) at shutdown, after shutdown_posture', runtime=True),
    Spec('command_timeout_s', field_default(LinkConfig, 'command_timeout_s'),
         'no /cmd_vel for this long (wall s) stops the walk (> 0)', low=0.0, high=60.0),
    Spec('max_step_gait', field_default(LinkConfig, 'max_step_gait'),
         "move config with ALMotion's largest steps, so that 0.16 m/s is reachable"),
    Spec('max_forward_mps', LIMIT_DEFAULTS.max_forward, 'forward speed limit of /cmd_vel (> 0)', low=0.0, high=1.0),
    Spec('max_backward_mps', LIMIT_DEFAULTS.max_backward, 'backward speed limit (> 0)', low=0.0, high=1.0),
    Spec('max_lateral_mps', LIMIT_DEFAULTS.max_sideways, 'sideways speed limit (> 0)', low=0.0, high=1.0),
    Spec('max_yaw_rate_rps', LIMIT_DEFAULTS.max_turn, 'turning rate limit, rad/s (> 0)', low=0.0, high=5.0),
    Spec('odom_rate_hz', field_default(LinkConfig, 'odom_rate_hz'), '/odom rate, wall time (> 0)', low=0.0, high=200.0),
    Spec('odom_use_sensors', field_default(LinkConfig, 'odom_use_sensors'),
         'the torso pose (getPosition) from the joint sensors rather than the commands'),
    Spec('joint_states_rate_hz', field_default(LinkConfig, 'joint_states_rate_hz'), '/joint_states rate (> 0)',
         low=0.0, high=200.0),
    Spec('scan_source', field_default(LinkConfig, 'scan_source'),
         f'{" | ".join(SCAN_SOURCES)}: ALLaser of the NAO laser head, or no /scan (another driver publishes it)'),
    Spec('scan_rate_hz', field_default(LaserSpec, 'rate_hz'), '/scan rate (> 0)', low=0.0, high=100.0),
    Spec('missing_beam_value', field_default(LinkConfig, 'missing_beam_value'),
         f'{" | ".join(MISSING_BEAM_VALUES)}: a beam ALLaser wrote no row for (an URG error code or nothing within '
         f'range) is NaN, unknown (REP 117), or +inf, no return'),
    Spec('heartbeat_rate_hz', field_default(LinkConfig, 'heartbeat_rate_hz'),
         'rate of the ALMemory heartbeat the on-robot watchdog watches (> 0)', low=0.0, high=100.0),
    Spec('publish_sonar', field_default(LinkConfig, 'publish_sonar'), 'publish sonar/left and sonar/right'),
    Spec('sonar_rate_hz', field_default(LinkConfig, 'sonar_rate_hz'), 'sonar rate (> 0)', low=0.0, high=100.0),
)
LINK_FIELDS = ('command_timeout_s', 'odom_rate_hz', 'joint_states_rate_hz', 'sonar_rate_hz', 'scan_source',
               'missing_beam_value', 'heartbeat_rate_hz', 'publish_sonar', 'wake_up_on_start', 'start_posture',
               'posture_speed', 'max_step_gait',
               'odom_use_sensors', 'shutdown_posture', 'rest_on_shutdown', 'reconnect_initial_s', 'reconnect_max_s')


def link_config_from(values: dict) -> LinkConfig:
    """The link's configuration from the parameter values, at start and for every runtime change (ValueError)."""
    connection = ConnectionSettings(
        ip=values['nao_ip'], port=values['nao_port'], user=values['nao_user'], password=values['nao_password'],
        **{name: values[name] for name in ('connect_timeout_s', 'call_timeout_s', 'motion_timeout_s')})
    limits = WalkLimits(**{field: check_positive(name, values[name]) for name, field in LIMIT_PARAMETERS.items()})
    laser = LaserSpec(rate_hz=check_positive('scan_rate_hz', values['scan_rate_hz']))
    return LinkConfig(connection=connection, limits=limits, laser=laser, **{name: values[name] for name in LINK_FIELDS})


class NaoBridgeNode(Node):
    def __init__(self):
        super().__init__('nao_bridge')
        if self.get_parameter('use_sim_time').value:
            raise ValueError('use_sim_time must be false: nao_bridge runs a real robot on wall time (no /clock)')
        self.config = link_config_from(declare(self, PARAMETERS))
        self.link = RobotLink(self.config, self)

        self.odom_publisher = self.create_publisher(Odometry, '/odom', 10)
        self.joint_publisher = self.create_publisher(JointState, '/joint_states', 10)
        self.description_publisher = publish_robot_description(self)
        self.scan_publisher = (self.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
                               if self.config.scan_source == 'laser_head' else None)
        self.sonar_publishers = ([self.create_publisher(Range, topic, 10) for topic in ('sonar/left', 'sonar/right')]
                                 if self.config.publish_sonar else [])
        self.create_subscription(Twist, '/cmd_vel', self.on_cmd_vel, 10)
        self.create_service(Trigger, '/nao/wake_up', self.on_wake_up)
        self.create_timer(1.0, self.check_link)
        watch(self, PARAMETERS, link_config_from, self.apply)
        self.add_on_set_parameters_callback(self.keep_wall_time)

    @staticmethod
    def keep_wall_time(parameters):
        """use_sim_time stays false at runtime too: without /clock every stamp would freeze at 0."""
        if any(p.name == 'use_sim_time' and p.value for p in parameters):
            return SetParametersResult(successful=False, reason='use_sim_time must stay false: nao_bridge runs '
                                                                'a real robot on wall time (no /clock)')
        return SetParametersResult(successful=True)

    def apply(self, config, changed):
        """Runtime changes: only the shutdown actions, which the link reads when it closes."""
        self.config = self.link.config = config
        self.get_logger().info(f'{", ".join(changed)} changed: at shutdown posture '
                               f'{config.shutdown_posture or "none"}, rest {config.rest_on_shutdown}')

    # ROS -> robot
    def on_cmd_vel(self, msg):
        try:
            self.link.command(msg.linear.x, msg.linear.y, msg.angular.z)
        except ValueError as error:
            self.get_logger().warn(f'/cmd_vel ignored: {error}', throttle_duration_sec=2.0)

    def on_wake_up(self, request, response):
        """Wake the robot and stand it up; blocks this executor meanwhile (the robot is resting: nothing moves)."""
        settings = self.config.connection
        self.get_logger().info('/nao/wake_up called: waking the robot and standing it up')
        response.success, response.message = self.link.wake_up(3 * settings.motion_timeout_s + settings.call_timeout_s)
        self.log('info' if response.success else 'warn', f'/nao/wake_up: {response.message}')
        return response

    def check_link(self):
        if self.link.failure is not None:
            raise LinkFailed(f'the NAOqi link failed: {self.link.failure!r}')

    # robot -> ROS (called from the link thread, which main() joins before the node goes)
    def _stamp(self, acquired_at):
        """ROS time of a link-clock instant: now, less how long ago the robot read it."""
        age = max(0.0, self.link.clock() - acquired_at)
        return (self.get_clock().now() - Duration(nanoseconds=round(age * 1e9))).to_msg()

    def odometry(self, pose, twist, acquired_at):
        msg = Odometry()
        msg.header.stamp = self._stamp(acquired_at)
        msg.header.frame_id = 'odom'
        msg.child_frame_id = 'base_link'
        x, y, yaw = pose
        msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
        msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.angular.z = twist
        self.odom_publisher.publish(msg)

    def joint_state(self, names, positions, acquired_at):
        msg = JointState()
        msg.header.stamp = self._stamp(acquired_at)
        msg.name = list(names)
        msg.position = [float(value) for value in positions]
        self.joint_publisher.publish(msg)

    def scan(self, ranges, acquired_at):
        spec = self.config.laser
        msg = LaserScan()
        msg.header.stamp = self._stamp(acquired_at)
        msg.header.frame_id = 'laser'
        msg.angle_min, msg.angle_max, msg.angle_increment = spec.angle_min, spec.angle_max, spec.angle_increment
        msg.scan_time = spec.scan_period
        msg.range_min, msg.range_max = spec.range_min, spec.range_max
        msg.ranges = ranges.astype(float).tolist()
        self.scan_publisher.publish(msg)

    def sonar(self, left, right, acquired_at):
        stamp = self._stamp(acquired_at)
        for publisher, frame, value in zip(self.sonar_publishers, SONAR_FRAMES, (left, right)):
            msg = Range()
            msg.header.stamp = stamp
            msg.header.frame_id = frame
            msg.radiation_type = Range.ULTRASOUND
            msg.field_of_view = SONAR_FIELD_OF_VIEW_RAD
            msg.min_range, msg.max_range = SONAR_MIN_RANGE_M, SONAR_MAX_RANGE_M
            msg.range = float(value)
            publisher.publish(msg)

    def log(self, level, message):
        # One call site per severity: rclpy refuses a call site whose severity changes.
        logger = self.get_logger()
        if level == 'error':
            logger.error(message)
        elif level == 'warn':
            logger.warning(message)
        else:
            logger.info(message)


def main(args=None):
    """Run the bridge; leave the process without finalizing the interpreter.

    libqi's worker threads outlive the closed session and still hold Python objects. At interpreter
    finalization a thread of theirs that takes the GIL is ended by pthread_exit, whose forced unwind their
    catch-all swallows, and glibc aborts the process ("FATAL: exception not rethrown", exit -6: 4 of 20 runs
    of the bridge's tests in tests/sim_node/test_node_shutdown.py, 0 of 15 since). Everything that needs
    closing (the robot stopped, the session, the node, the ROS context, its logging and shared memory) is
    closed by then."""
    exit_code = run(args)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(exit_code)


def run(args=None):
    stop = StopSignals()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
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
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    exit_code = 0
    try:
        stop.spin(executor)
    except LinkFailed as error:
        node.get_logger().fatal(str(error))
        exit_code = 1
    finally:
        node.link.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return exit_code


if __name__ == '__main__':
    sys.exit(main())
