"""ROS node `nao_sim`: the pybullet NAO and its room, publishing what a real NAO with a laser head gives.

The simulation runs in its own thread and owns sim time: every control step it
publishes /clock, /odom (the commanded motion integrated without noise, so it
drifts from the truth as a real NAO's does) and /sim/ground_truth (evaluation
only, frame `map` = the start pose); every 0.1 s of sim time /scan,
/joint_states and /sim/obstacles (the true poses of the moving obstacles at
the scan's sim time (the obstacles' clock starts at the robot's first step,
simulation.py), a visualization_msgs/MarkerArray in `map`: one marker per
moving obstacle, id = its index in the scenario's obstacles, an empty array
when nothing moves; evaluation and viewers only, no navigation node reads it);
every second /sim/status. The main thread spins the executor:
/cmd_vel is stamped with the sim time it arrived at (so the 0.5 s watchdog
works in sim time) and applied at the next step. Before each step the
lockstep (pacing.CommandLockstep) may hold the clock until a command arrives;
after it the pacer holds sim time to the real-time factor.
"""
from dataclasses import dataclass
import math
import sys
import threading
import time
import traceback

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist
from nao_foql_msgs.msg import LandmarkArray, SimStatus
from nav_msgs.msg import Odometry, Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from nao_foql_sim.collisions import ROBOT_MOVING
from nao_foql_sim.pacing import (
    TIME_EPSILON_S, CommandLockstep, LockstepConfig, Permit, RealTimePacer, fallback_real_time_factor)
from nao_foql_sim.parameters import Spec, declare, watch
from nao_foql_sim.robot_description import publish_robot_description
from nao_foql_sim.scenario import Pose2D, load_scenario
from nao_foql_sim.simulation import SimConfig, Simulation
from nao_foql_sim.stop_signals import StopSignals
from nao_foql_sim.world import MODELS

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATUS_PERIOD_S = 1.0
STALL_STEPS = 5
"""The pacer re-bases after falling this many control periods behind (0.1 s of sim time at 50 Hz)."""
LOG_THROTTLE_S = 10.0
OBSTACLE_MARKER_NS = 'sim_obstacles'
OBSTACLE_MARKER_COLOUR = (0.55, 0.25, 0.75, 0.8)

SIM_DEFAULTS, LOCKSTEP_DEFAULTS = SimConfig(), LockstepConfig()
PARAMETERS = (
    Spec('scenario', 'paper_two_obstacles', 'a shipped scenario name or the path of a scenario YAML file'),
    Spec('seed', SIM_DEFAULTS.seed, 'seed of the motion and laser noise streams', low=0, high=2**31 - 1),
    Spec('real_time_factor', 1.0, 'sim time / wall time at most; 0 = as fast as possible', runtime=True,
         low=0.0, high=100.0),
    Spec('control_rate_hz', SIM_DEFAULTS.control_rate_hz,
         'walker and /clock step rate; a whole multiple of the 10 Hz scan', low=10.0, high=1000.0),
    Spec('motion_noise_q', -1.0, "Eq. 1 noise, standard deviation per 0.1 m of travel; < 0 = the scenario's",
         low=-1.0, high=1.0),
    Spec('command_timeout_s', SIM_DEFAULTS.command_timeout_s,
         'sim seconds without /cmd_vel after which the robot stops (watchdog)', low=0.0, high=10.0),
    Spec('gui', SIM_DEFAULTS.gui, 'open the pybullet window (needs a display)'),
    Spec('model', SIM_DEFAULTS.model, f'robot model: {" | ".join(MODELS)}'),
    Spec('obstacle_clock', SIM_DEFAULTS.obstacle_clock,
         "when the moving obstacles' clock starts: first_motion (the robot's first step) | sim_start"),
    Spec('lockstep', LOCKSTEP_DEFAULTS.lockstep,
         'hold /clock to at most command_lead_s beyond the last /cmd_vel; false = free-running', runtime=True),
    Spec('command_lead_s', LOCKSTEP_DEFAULTS.command_lead_s,
         'sim seconds the clock may run beyond the last /cmd_vel; must be >= the velocity source period, '
         'or the graph stalls until lockstep_wait_s', runtime=True, low=0.0, high=10.0),
    Spec('lockstep_wait_s', LOCKSTEP_DEFAULTS.lockstep_wait_s,
         'wall seconds without /cmd_vel after which the clock runs on at <= real time', runtime=True,
         low=0.0, high=60.0),
)


@dataclass(frozen=True)
class SimSettings:
    """What the parameters configure: the simulation, its pace and the lockstep."""

    sim: SimConfig
    real_time_factor: float | None   # None: as fast as possible
    lockstep: LockstepConfig


def settings_from(values: dict) -> SimSettings:
    """The node's settings from its parameter values, at start and for every runtime change (ValueError: refused)."""
    q = values['motion_noise_q']
    sim = SimConfig(control_rate_hz=values['control_rate_hz'], motion_noise_q=None if q < 0.0 else q,
                    command_timeout_s=values['command_timeout_s'], seed=values['seed'], gui=values['gui'],
                    model=values['model'], obstacle_clock=values['obstacle_clock'])
    factor = values['real_time_factor']
    if not (math.isfinite(factor) and factor >= 0.0):
        raise ValueError(f'real_time_factor must be a number >= 0 (0: as fast as possible), got {factor!r}')
    lockstep = LockstepConfig(values['lockstep'], values['command_lead_s'], values['lockstep_wait_s'])
    if lockstep.command_lead_s < sim.control_period - TIME_EPSILON_S:
        raise ValueError(f'command_lead_s must be at least one control period ({sim.control_period:g} s), '
                         f'got {lockstep.command_lead_s!r}')
    return SimSettings(sim, None if factor == 0.0 else factor, lockstep)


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


def factor_text(factor):
    return 'as fast as possible' if factor is None else f'{factor:g}x real time'


class SimNode(Node):
    def __init__(self):
        super().__init__('nao_sim')
        values = declare(self, PARAMETERS)
        settings = settings_from(values)
        self.scenario = load_scenario(values['scenario'])
        self.config = settings.sim
        self.real_time_factor = settings.real_time_factor
        self.sim = Simulation(self.scenario, self.config)
        self._stopping = threading.Event()
        self.pacer = RealTimePacer(self.real_time_factor, max_lag_s=STALL_STEPS * self.config.control_period,
                                   sleep=self._stopping.wait)
        self.lockstep = CommandLockstep(settings.lockstep)
        self._lockstep_config = settings.lockstep
        start = self.scenario.start
        self._start = (start.x, start.y, start.yaw)
        self._command = None              # ((vx, vy, wz), sim time received)
        self._last_command_time = -math.inf
        self._command_lock = threading.Lock()
        self._reset_requested = threading.Event()
        self.failure = None
        self.clock_publisher = self.create_publisher(Clock, '/clock', 10)
        self.scan_publisher = self.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
        self.odom_publisher = self.create_publisher(Odometry, '/odom', 10)
        self.truth_publisher = self.create_publisher(Odometry, '/sim/ground_truth', 10)
        self.joint_publisher = self.create_publisher(JointState, '/joint_states', 10)
        self.status_publisher = self.create_publisher(SimStatus, '/sim/status', 10)
        self.description_publisher = publish_robot_description(self)
        self.obstacles_publisher = self.create_publisher(MarkerArray, '/sim/obstacles', 10)
        self.create_subscription(Twist, '/cmd_vel', self.on_cmd_vel, 10)
        self.create_service(Trigger, '/sim/reset', self.on_reset)
        if self.config.gui:
            self.create_subscription(Path, '/foql/path', self.on_path, LATCHED)
            self.create_subscription(LandmarkArray, '/slam/landmarks', self.on_landmarks, 10)
        watch(self, PARAMETERS, settings_from, self.apply)
        lockstep = settings.lockstep
        self.get_logger().info(
            f'scenario {self.scenario.name} ({self.scenario.source}), q={self.sim.motion_noise_q}, seed '
            f'{self.config.seed}, {factor_text(self.real_time_factor)}, lockstep '
            f'{f"on (command_lead_s {lockstep.command_lead_s:g})" if lockstep.lockstep else "off"}, '
            f'laser at {self.sim.laser_offset}')

    def apply(self, settings, changed):
        """Runtime changes (only the runtime parameters can differ): the pace and the lockstep."""
        self.real_time_factor = settings.real_time_factor
        self._lockstep_config = settings.lockstep
        self.lockstep.configure(settings.lockstep)
        self.get_logger().info(f'{", ".join(changed)} changed: {factor_text(settings.real_time_factor)}, '
                               f'{settings.lockstep}')

    def on_cmd_vel(self, msg):
        values = (msg.linear.x, msg.linear.y, msg.angular.z)
        if not all(math.isfinite(v) for v in values):
            self.get_logger().warn(f'/cmd_vel with non-finite values {values} ignored', throttle_duration_sec=2.0)
            return
        received_at = self.sim.sim_time
        with self._command_lock:
            self._command = (values, received_at)
        self.lockstep.command_received(received_at)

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
        """The simulation thread; an error ends it, logged, and kept in self.failure for main()."""
        try:
            self._loop()
        except Exception:
            self.failure = traceback.format_exc()
            self.get_logger().fatal(f'the simulation failed:\n{self.failure}')

    def stop(self):
        """Ends the simulation thread at its next step, or at once if it is waiting (any thread)."""
        self._stopping.set()
        self.lockstep.stop()

    def _loop(self):
        next_status = 0.0
        self._contacts_logged = 0
        self._wall_start = time.monotonic()
        permit = None
        while True:
            admission = self.lockstep.admit(self.sim.sim_time + self.sim.dt)
            if admission.permit is Permit.STOPPED:
                return
            if admission.permit is not permit:
                self.log_permit(permit, admission.permit)
                permit = admission.permit
            self.pacer.set_real_time_factor(fallback_real_time_factor(self.real_time_factor)
                                            if permit is Permit.NO_COMMANDS else self.real_time_factor)
            if self._reset_requested.is_set():
                self._reset_requested.clear()
                self.sim.reset()
                self._contacts_logged = 0
                self.get_logger().info('reset to the start pose')
            with self._command_lock:
                command, self._command = self._command, None
            if command is not None:
                velocity, received_at = command
                self.sim.set_command(*velocity, t=received_at)
                self._last_command_time = received_at
            self.publish_step(self.sim.step())
            self.log_contacts()
            if self.sim.sim_time >= next_status:
                next_status += STATUS_PERIOD_S
                self.status_publisher.publish(self.status_message(to_time(self.sim.sim_time)))
            dropped = self.pacer.wait(self.sim.sim_time)
            if dropped and not admission.held:
                self.get_logger().warn(
                    f'fell {dropped:.2f} s of sim time behind {factor_text(self.pacer.real_time_factor)} '
                    f'(stopped or slow machine): pacing re-based, the lost time is not made up',
                    throttle_duration_sec=LOG_THROTTLE_S)

    def log_contacts(self):
        """A line for each collision that started (a reset starts the list again)."""
        contacts = self.sim.contacts
        for contact in contacts[self._contacts_logged:]:
            x, y, _ = self.map_pose(Pose2D(contact.x, contact.y, 0.0))
            if contact.kind == ROBOT_MOVING:
                self.get_logger().warn(f'collision at sim time {contact.sim_time:.2f} s: the robot moved into '
                                       f'{contact.body} at ({x:.2f}, {y:.2f}) in map')
            else:
                self.get_logger().info(f'contact at sim time {contact.sim_time:.2f} s: {contact.body} walked into '
                                       f'the robot standing at ({x:.2f}, {y:.2f}) in map')
        self._contacts_logged = len(contacts)

    def log_permit(self, previous, permit):
        """One line when lockstep starts holding the clock and one when it stops (throttled if it flaps)."""
        config, logger = self._lockstep_config, self.get_logger()
        fallback_pace = factor_text(fallback_real_time_factor(self.real_time_factor))
        if permit is Permit.COMMANDED:
            logger.info(f'lockstep: /clock now runs at most {config.command_lead_s:g} s of sim time beyond the '
                        f'last /cmd_vel', throttle_duration_sec=LOG_THROTTLE_S)
        elif permit is Permit.NO_COMMANDS and previous is None:
            logger.info(f'no /cmd_vel yet: /clock runs at {fallback_pace} until the first command')
        elif permit is Permit.NO_COMMANDS:
            logger.warn(f'no /cmd_vel for {config.lockstep_wait_s:g} s: clock runs on at {fallback_pace}, robot '
                        f'stopped by the watchdog {self.config.command_timeout_s:g} s (sim) after the last command',
                        throttle_duration_sec=LOG_THROTTLE_S)

    def publish_step(self, ranges):
        stamp = to_time(self.sim.sim_time)
        self.clock_publisher.publish(Clock(clock=stamp))
        odom = self.sim.odometry()
        self.odom_publisher.publish(odometry_message(odom, stamp, 'odom', odom.x, odom.y, odom.yaw))
        truth = self.sim.ground_truth()
        self.truth_publisher.publish(odometry_message(truth, stamp, 'map', *self.map_pose(truth)))
        if ranges is not None:
            self.scan_publisher.publish(self.scan_message(ranges, stamp))
            self.joint_publisher.publish(self.joint_message(stamp))
            self.obstacles_publisher.publish(self.obstacles_message(stamp))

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

    def obstacles_message(self, stamp):
        """The moving obstacles now, in `map` (the same frame and transformation as /sim/ground_truth)."""
        markers = MarkerArray()
        for state in self.sim.moving_obstacles():
            obstacle = state.obstacle
            x, y, yaw = self.map_pose(Pose2D(state.x, state.y, obstacle.yaw))
            marker = Marker()
            marker.header.stamp = stamp
            marker.header.frame_id = 'map'
            marker.ns = OBSTACLE_MARKER_NS
            marker.id = state.index
            marker.action = Marker.ADD
            marker.pose.position.x, marker.pose.position.y = float(x), float(y)
            marker.pose.position.z = obstacle.height / 2.0
            marker.pose.orientation.z, marker.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
            if obstacle.shape == 'cylinder':
                marker.type = Marker.CYLINDER
                marker.scale.x = marker.scale.y = 2.0 * obstacle.radius
                marker.scale.z = obstacle.height
            else:
                marker.type = Marker.CUBE
                marker.scale.x, marker.scale.y, marker.scale.z = (float(v) for v in obstacle.size)
            marker.color.r, marker.color.g, marker.color.b, marker.color.a = OBSTACLE_MARKER_COLOUR
            markers.markers.append(marker)
        return markers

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
        msg.collisions_hit_standing = status.collisions_hit_standing
        msg.obstacle_clock_start = status.obstacle_clock_start
        msg.min_clearance = status.min_clearance
        msg.commanded = status.sim_time - self._last_command_time <= self.config.command_timeout_s
        return msg


def main(args=None):
    stop = StopSignals()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = SimNode()
    except (ValueError, RuntimeError, rclpy.exceptions.ParameterException) as error:
        print(f'nao_sim: refusing to start: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    simulation = threading.Thread(target=node.run, name='simulation')
    simulation.start()
    try:
        stop.spin(executor, simulation.is_alive)
    finally:
        node.stop()
        simulation.join()
        executor.shutdown()
        node.sim.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 1 if node.failure else 0


if __name__ == '__main__':
    sys.exit(main())
