"""ROS node `nao_sim`: the pybullet NAO and its room, publishing what a real NAO with a laser head gives.

The simulation runs in its own thread and owns sim time: every control step it
publishes /clock, /odom (the commanded motion integrated without noise, so it
drifts from the truth as a real NAO's does) and /sim/ground_truth (evaluation
only, frame `map` = the start pose); every 0.1 s of sim time /scan and
/joint_states; every second /sim/status. /cmd_vel is read by the executor
thread and applied at the next step, stamped with the sim time it arrived at,
so the 0.5 s watchdog works in sim time.
"""
import math
import sys
import threading
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist
from nao_foql_msgs.msg import LandmarkArray, SimStatus
from nav_msgs.msg import Odometry, Path
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan
from std_srvs.srv import Trigger

from nao_foql_sim.scenario import load_scenario
from nao_foql_sim.simulation import RealTimePacer, SimConfig, Simulation

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATUS_PERIOD_S = 1.0


def to_time(seconds):
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def odometry_message(state, stamp, frame_id, x, y, yaw):
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.child_frame_id = 'base_link'
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = float(state.vx), float(state.vy)
    msg.twist.twist.angular.z = float(state.wz)
    return msg


class SimNode(Node):
    def __init__(self):
        super().__init__('nao_sim')
        scenario_name = self.declare_parameter('scenario', 'paper_two_obstacles').value
        defaults = SimConfig()
        rtf = self.declare_parameter('real_time_factor', 1.0).value
        if not (isinstance(rtf, (int, float)) and math.isfinite(rtf) and rtf >= 0.0):
            raise ValueError(f'real_time_factor must be a number >= 0 (0: as fast as possible), got {rtf!r}')
        q = self.declare_parameter('motion_noise_q', -1.0).value
        self.scenario = load_scenario(scenario_name)
        self.config = SimConfig(
            control_rate_hz=self.declare_parameter('control_rate_hz', defaults.control_rate_hz).value,
            motion_noise_q=None if q < 0.0 else q,
            command_timeout_s=self.declare_parameter('command_timeout_s', defaults.command_timeout_s).value,
            seed=self.declare_parameter('seed', defaults.seed).value,
            gui=self.declare_parameter('gui', defaults.gui).value,
            model=self.declare_parameter('model', defaults.model).value)
        self.sim = Simulation(self.scenario, self.config)
        self.pacer = RealTimePacer(rtf if rtf > 0.0 else None)
        start = self.scenario.start
        self._start = (start.x, start.y, start.yaw)
        self._command = None
        self._last_command_time = -math.inf
        self._command_lock = threading.Lock()
        self._reset_requested = threading.Event()
        self.running = True
        self.clock_publisher = self.create_publisher(Clock, '/clock', 10)
        self.scan_publisher = self.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
        self.odom_publisher = self.create_publisher(Odometry, '/odom', 10)
        self.truth_publisher = self.create_publisher(Odometry, '/sim/ground_truth', 10)
        self.joint_publisher = self.create_publisher(JointState, '/joint_states', 10)
        self.status_publisher = self.create_publisher(SimStatus, '/sim/status', 10)
        self.create_subscription(Twist, '/cmd_vel', self.on_cmd_vel, 10)
        self.create_service(Trigger, '/sim/reset', self.on_reset)
        if self.config.gui:
            self.create_subscription(Path, '/foql/path', self.on_path, LATCHED)
            self.create_subscription(LandmarkArray, '/slam/landmarks', self.on_landmarks, 10)
        self.get_logger().info(
            f'scenario {self.scenario.name} ({self.scenario.source}), q={self.sim.motion_noise_q}, seed '
            f'{self.config.seed}, real-time factor {"max" if rtf == 0 else rtf}, laser at {self.sim.laser_offset}')

    def on_cmd_vel(self, msg):
        values = (msg.linear.x, msg.linear.y, msg.angular.z)
        if not all(math.isfinite(v) for v in values):
            self.get_logger().warn(f'/cmd_vel with non-finite values {values} ignored', throttle_duration_sec=2.0)
            return
        with self._command_lock:
            self._command = values

    def on_reset(self, _request, response):
        self._reset_requested.set()
        response.success = True
        response.message = 'robot back at the start pose; sim time keeps running'
        return response

    def world_from_map(self, points_xy):
        x0, y0, yaw0 = self._start
        c, s = math.cos(yaw0), math.sin(yaw0)
        points = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        return np.column_stack([x0 + c * points[:, 0] - s * points[:, 1], y0 + s * points[:, 0] + c * points[:, 1]])

    def on_path(self, msg):
        self.sim.draw_path(self.world_from_map([[p.pose.position.x, p.pose.position.y] for p in msg.poses]))

    def on_landmarks(self, msg):
        self.sim.draw_landmarks(self.world_from_map([[lm.position.x, lm.position.y] for lm in msg.landmarks]))

    def map_pose(self, truth):
        """True pose relative to the start pose: the `map` frame's origin (DESIGN.md)."""
        x0, y0, yaw0 = self._start
        dx, dy = truth.x - x0, truth.y - y0
        c, s = math.cos(yaw0), math.sin(yaw0)
        yaw = math.atan2(math.sin(truth.yaw - yaw0), math.cos(truth.yaw - yaw0))
        return c * dx + s * dy, -s * dx + c * dy, yaw

    def run(self):
        """The simulation loop (its own thread): step, publish, keep pace."""
        next_status = 0.0
        self._wall_start = time.monotonic()
        while self.running and rclpy.ok(context=self.context):
            if self._reset_requested.is_set():
                self._reset_requested.clear()
                self.sim.reset()
                self.get_logger().info('reset to the start pose')
            with self._command_lock:
                command, self._command = self._command, None
            if command is not None:
                self.sim.set_command(*command)
                self._last_command_time = self.sim.sim_time
            ranges = self.sim.step()
            stamp = to_time(self.sim.sim_time)
            self.clock_publisher.publish(Clock(clock=stamp))
            odom = self.sim.odometry()
            self.odom_publisher.publish(odometry_message(odom, stamp, 'odom', odom.x, odom.y, odom.yaw))
            truth = self.sim.ground_truth()
            self.truth_publisher.publish(odometry_message(truth, stamp, 'map', *self.map_pose(truth)))
            if ranges is not None:
                self.scan_publisher.publish(self.scan_message(ranges, stamp))
                self.joint_publisher.publish(self.joint_message(stamp))
            if self.sim.sim_time >= next_status:
                next_status += STATUS_PERIOD_S
                self.status_publisher.publish(self.status_message(stamp))
            self.pacer.wait(self.sim.sim_time)

    def scan_message(self, ranges, stamp):
        laser = self.config.laser
        msg = LaserScan()
        msg.header.stamp = stamp
        msg.header.frame_id = 'laser'
        msg.angle_min, msg.angle_max, msg.angle_increment = laser.angle_min, laser.angle_max, laser.angle_increment
        msg.time_increment = 0.0
        msg.scan_time = laser.scan_period
        msg.range_min, msg.range_max = laser.range_min, laser.range_max
        msg.ranges = ranges.astype(np.float32).tolist()
        return msg

    def joint_message(self, stamp):
        msg = JointState()
        msg.header.stamp = stamp
        msg.name = list(self.sim.joint_names)
        msg.position = self.sim.joint_positions().astype(float).tolist()
        return msg

    def status_message(self, stamp):
        status = self.sim.status()
        msg = SimStatus()
        msg.header.stamp = stamp
        msg.sim_time = status.sim_time
        wall = time.monotonic() - self._wall_start
        msg.real_time_factor = status.sim_time / wall if wall > 0 else 0.0
        msg.collisions = status.collisions
        msg.min_clearance = status.min_clearance
        msg.commanded = status.sim_time - self._last_command_time <= self.config.command_timeout_s
        return msg

    def close(self):
        self.running = False
        self.sim.close()


def main(args=None):
    rclpy.init(args=args)
    try:
        node = SimNode()
    except (ValueError, RuntimeError, rclpy.exceptions.ParameterException) as error:
        print(f'nao_sim: refusing to start: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        node.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.running = False
        executor.shutdown(timeout_sec=1.0)
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
