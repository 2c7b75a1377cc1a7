"""ROS node `safety_stop`: input_topic (the controller's Twist) + /scan -> output_topic (/cmd_vel) + ~/state.

Sits between the velocity source and the robot, as Nav2's Collision Monitor
does: every input command is republished at once, unchanged, or as zero while
the stop zone (stop_zone.py) is occupied, the scan is blind or stale, or the
command is missing or not finite (safety_stop.py). Every scan re-decides the
last command, so a stop takes effect with the first scan that shows it, even
if the controller is slow. The simulator runs in lockstep with /cmd_vel, so
zero commands are republished as promptly as any other.
"""
import math
import signal
import sys
from dataclasses import fields

import rclpy
from geometry_msgs.msg import Twist
from nao_foql_msgs.msg import SafetyStatus
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time
from sensor_msgs.msg import LaserScan

from nao_safety.parameters import Spec, declare, watch
from nao_safety.safety_stop import SafetyStop, SafetyStopConfig
from nao_safety.stop_zone import (BAD_COMMAND, CLEAR, NO_COMMAND, OBSTACLE, SCAN_BLIND, SCAN_STALE,
                                  StopZoneConfig, scan_in_base)

DEFAULT = SafetyStopConfig()
SPECS = [
    Spec('input_topic', '/cmd_vel_nav', 'Twist from the velocity source (the controller)'),
    Spec('output_topic', '/cmd_vel', 'Twist to the robot: the input, or zero while stopped'),
    Spec('laser_frame', 'laser', 'frame_id of the scans; scans in another frame are dropped'),
    Spec('laser_x', DEFAULT.zone.laser_x, 'base_link -> laser offset, x [m] (urdf/nao.urdf)', low=-1.0, high=1.0),
    Spec('laser_y', DEFAULT.zone.laser_y, 'base_link -> laser offset, y [m]', low=-1.0, high=1.0),
    Spec('laser_yaw', DEFAULT.zone.laser_yaw, 'base_link -> laser yaw [rad]', low=-math.pi, high=math.pi),
    Spec('stop_distance_m', DEFAULT.zone.stop_distance_m,
         'nothing may come closer than this (robot centre to return) while moving [m]', True, 0.0, 5.6),
    Spec('reaction_time_s', DEFAULT.zone.reaction_time_s,
         'scan period + command period + latency; the zone reaches stop_distance_m + |v| * this [s]', True, 0.0, 5.0),
    Spec('min_points', DEFAULT.zone.min_points,
         'returns inside the zone that stop the robot (at most the 667 beams of the laser)', True, 1, 667),
    Spec('min_valid_fraction', DEFAULT.zone.min_valid_fraction,
         'below this fraction of valid beams (REP 117) along the motion the scan is blind: stopped', True, 0.0, 1.0),
    Spec('scan_timeout_s', DEFAULT.scan_timeout_s, 'no fresh scan for this long: stopped (scan stale) [s]',
         True, 0.0, 10.0),
    Spec('command_timeout_s', DEFAULT.command_timeout_s, 'no input command for this long: one zero command [s]',
         True, 0.0, 10.0),
]
ZONE_FIELDS = [f.name for f in fields(StopZoneConfig)]
ZERO = Twist()
REEVALUATE_PERIOD_S = 0.05   # stale scans and missing commands are noticed within this [s, node clock]
STATE_PERIOD_S = 1.0
SPIN_PERIOD_S = 0.1          # the longest a stop signal waits to be noticed [s, wall]
LOG_THROTTLE_S = 1.0         # repeated warnings about dropped input [s, wall]


def build(values) -> SafetyStopConfig:
    """The configuration from parameter values (at start and for every runtime change); ValueError if refused."""
    for name in ('input_topic', 'output_topic', 'laser_frame'):
        if not values[name]:
            raise ValueError(f'{name} must not be empty')
    return SafetyStopConfig(zone=StopZoneConfig(**{name: values[name] for name in ZONE_FIELDS}),
                            scan_timeout_s=values['scan_timeout_s'], command_timeout_s=values['command_timeout_s'])


def seconds(time) -> float:
    return time.nanoseconds * 1e-9


def is_moving(twist) -> bool:
    return any(value != 0.0 for value in (twist.linear.x, twist.linear.y, twist.linear.z,
                                          twist.angular.x, twist.angular.y, twist.angular.z))


class SafetyStopNode(Node):
    def __init__(self):
        super().__init__('safety_stop')
        values = declare(self, SPECS)
        self.stop = SafetyStop(build(values))
        self.laser_frame = values['laser_frame']
        self.input_topic = self.resolve_topic_name(values['input_topic'])
        output_topic = self.resolve_topic_name(values['output_topic'])
        if self.input_topic == output_topic:
            raise ValueError(f'input_topic and output_topic are both {output_topic}: '
                             f'the node would read its own output')
        watch(self, SPECS, build, self.on_config)
        self.output = self.create_publisher(Twist, output_topic, 10)
        self.state = self.create_publisher(SafetyStatus, '~/state', 10)
        # /scan before the command: when both are waiting, the executor takes them in creation order (after
        # /clock), so a command is decided against the newest scan.
        self.create_subscription(LaserScan, '/scan', self.on_scan, qos_profile_sensor_data)
        self.create_subscription(Twist, self.input_topic, self.on_command, 10)
        self.create_timer(REEVALUATE_PERIOD_S, self.reevaluate)
        self.create_timer(STATE_PERIOD_S, self.on_state_timer)
        self.output_moving = False
        self.reported = None
        self.get_logger().info(f'{self.input_topic} -> {output_topic}: {self.stop.config}')
        self.decision = self.stop.decide(self.now())
        self.report(self.decision)

    def on_config(self, config, changed):
        self.stop.config = config
        self.get_logger().info(f'{", ".join(changed)} changed: {config}')
        self.reevaluate()

    def now(self) -> float:
        now = seconds(self.get_clock().now())
        jump = self.stop.check_clock(now)
        if jump > 0.0:
            self.get_logger().warn(f'clock went back {jump:.3f} s: scans and command forgotten')
        return now

    def on_command(self, msg):
        decision = self.stop.set_command(self.now(), (msg.linear.x, msg.linear.y, msg.linear.z,
                                                      msg.angular.x, msg.angular.y, msg.angular.z))
        self.publish(ZERO if decision.stopped else msg)
        self.report(decision)

    def on_scan(self, msg):
        if msg.header.frame_id != self.laser_frame:
            self.get_logger().warn(f'scan in frame "{msg.header.frame_id}", not "{self.laser_frame}": dropped',
                                   throttle_duration_sec=LOG_THROTTLE_S)
            return
        try:
            beams = scan_in_base(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max,
                                 self.stop.config.zone)
        except ValueError as error:
            self.get_logger().warn(f'unreadable scan ({error}): dropped', throttle_duration_sec=LOG_THROTTLE_S)
            return
        problem = self.stop.add_scan(self.now(), seconds(Time.from_msg(msg.header.stamp)), beams)
        if problem:
            self.get_logger().warn(problem, throttle_duration_sec=LOG_THROTTLE_S)
        self.reevaluate()

    def reevaluate(self):
        """Re-decide the last command now: a stop that a scan or a timeout brings takes effect at once."""
        decision = self.stop.decide(self.now())
        newly_without_command = decision.reason == NO_COMMAND and self.decision.reason != NO_COMMAND
        if decision.stopped and (self.output_moving or newly_without_command):
            self.publish(ZERO)
        self.report(decision)

    def publish(self, twist):
        self.output.publish(twist)
        self.output_moving = is_moving(twist)

    def report(self, decision):
        """Log and publish the state when the decision changes (stopped or its reason)."""
        self.decision = decision
        reported = (decision.stopped, decision.reason)
        if reported == self.reported:
            return
        self.reported = reported
        self.log_transition(decision)
        self.publish_state()

    def log_transition(self, decision):
        """One line per change of decision (repeats of the same decision log nothing)."""
        log, config = self.get_logger(), self.stop.config
        if decision.reason == OBSTACLE:
            log.warn(f'safety stop: {decision.points_in_zone} returns within {decision.zone_length_m:.3f} m along the '
                     f'motion (closest {decision.closest_m:.3f} m): zero velocity')
        elif decision.reason == SCAN_BLIND:
            log.warn(f'safety stop: only {100.0 * decision.valid_fraction:.0f} % of the beams along the motion are '
                     f'valid, under {100.0 * config.zone.min_valid_fraction:.0f} % (scan blind): zero velocity')
        elif decision.reason == SCAN_STALE:
            log.warn(f'safety stop: no fresh scan for more than {config.scan_timeout_s} s (scan stale): zero velocity')
        elif decision.reason == BAD_COMMAND:
            log.warn(f'safety stop: non-finite command {self.stop.command} (bad command): zero velocity')
        elif decision.reason == NO_COMMAND:
            since = 'yet' if self.stop.command is None else f'for more than {config.command_timeout_s} s'
            log.info(f'no command on {self.input_topic} {since}: zero velocity')
        elif decision.reason == CLEAR:
            log.info('safety stop released: stop zone clear')

    def on_state_timer(self):
        self.publish_state()
        publishers = self.count_publishers('/scan')
        if publishers > 1:
            self.get_logger().warn(f'{publishers} publishers on /scan: the robot moves only when every one of them '
                                   f'shows the zone clear', throttle_duration_sec=10.0)

    def publish_state(self):
        decision = self.decision
        msg = SafetyStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = 'base_link'
        msg.stopped = decision.stopped
        msg.reason = decision.reason
        msg.closest_m = decision.closest_m
        msg.points_in_zone = decision.points_in_zone
        msg.zone_length_m = decision.zone_length_m
        self.state.publish(msg)


class StopSignals:
    """SIGINT and SIGTERM only ask the node to stop; main() then takes it down in order.

    rclpy's own handlers shut the context down inside the signal, under a callback that may be publishing
    ("publisher's context is invalid", exit 1 with a traceback). Install before
    rclpy.init(signal_handler_options=NO).
    """

    def __init__(self):
        self.received = None
        for number in (signal.SIGINT, signal.SIGTERM):
            signal.signal(number, self._record)

    def _record(self, number, _frame):
        self.received = signal.Signals(number).name


def main(args=None):
    """Spin the node; exit code 2 if its parameters are refused, 0 on SIGINT/SIGTERM."""
    stop = StopSignals()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = SafetyStopNode()
    except (ValueError, rclpy.exceptions.ParameterException) as error:
        print(f'safety_stop: refusing to start: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while stop.received is None:
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
