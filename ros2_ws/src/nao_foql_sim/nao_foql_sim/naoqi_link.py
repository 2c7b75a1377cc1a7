"""The bridge's link to a real NAO: start-up, polling, the /cmd_vel watchdog and reconnection.

One thread owns the NAOqi session, so a robot that answers slowly (or not at
all) never blocks the ROS executor. Every period it forwards the newest
velocity command and polls what the topics need; the results go to a
listener (the ROS node), which only turns them into messages:

    listener.odometry((x, y, yaw), (vx, vy, wz))   # odom frame, base_link twist
    listener.joint_state(names, positions)          # JOINT_NAMES order, as the simulator
    listener.scan(ranges)                           # LaserSpec beam order (naoqi_laser.py)
    listener.sonar(left_m, right_m)
    listener.log(level, message)                    # 'info' | 'warn' | 'error'

Safety rules it keeps:
- a command older than command_timeout_s, or a zero command, stops the
  walk (ALMotion.stopMove) once; ALMotion.move itself has no timeout;
- every (re)connection starts with stopMove, so a robot left walking while
  the link was down stops as soon as the link is back, and only commands
  received after that move it again;
- while the link is down nothing is published (consumers see stale topics
  rather than made-up data) and reconnection is retried with exponential
  back-off;
- close() stops the walk and, if configured, goes to a posture and rests.

`odom` is the robot's pose at the first connection, as in the simulator:
NAOqi's FRAME_WORLD pose of that moment is subtracted from every later one.
The origin survives reconnections (NAOqi keeps its world frame while it
runs; a NAOqi restart resets it and would shift `odom`).
"""
from dataclasses import dataclass, field
from math import isfinite
import threading
import time

import numpy as np

from nao_foql_sim.laser import LaserSpec
from nao_foql_sim.naoqi_client import (
    LASER_MAX_ANGLE_KEY, LASER_MIN_ANGLE_KEY, LASER_VALUE_KEY, SONAR_KEYS, ConnectionSettings, NaoqiError,
    NaoRobot, max_step_move_config, open_session)
from nao_foql_sim.naoqi_laser import detecting_length_mm, laser_head_ranges, requested_opening
from nao_foql_sim.robot_model import JOINT_NAMES
from nao_foql_sim.walker import WalkLimits, rotate, wrap_angle

SCAN_SOURCES = ('laser_head', 'none')
"""laser_head: NAOqi's ALLaser; none: no /scan from the bridge (another driver publishes it)."""

SONAR_SUBSCRIBER = 'nao_bridge'
HEAD_LEVEL_TOLERANCE_RAD = 0.05
"""HeadPitch beyond this tilts the scan plane: the bridge says so (it cannot correct a tilted plane)."""


def check_positive(name: str, value) -> float:
    if isinstance(value, bool) or not (isinstance(value, (int, float)) and isfinite(value) and value > 0):
        raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
    return float(value)


@dataclass(frozen=True)
class LinkConfig:
    """Everything the link does besides where the robot is (ConnectionSettings); names are the node's parameters."""

    connection: ConnectionSettings
    limits: WalkLimits = field(default_factory=WalkLimits)
    laser: LaserSpec = field(default_factory=LaserSpec)
    command_timeout_s: float = 0.5
    odom_rate_hz: float = 20.0
    joint_states_rate_hz: float = 10.0
    sonar_rate_hz: float = 10.0
    scan_source: str = 'laser_head'
    publish_sonar: bool = True
    wake_up_on_start: bool = True
    start_posture: str = 'StandInit'
    posture_speed: float = 0.5
    max_step_gait: bool = True
    odom_use_sensors: bool = True
    shutdown_posture: str = ''
    rest_on_shutdown: bool = False
    reconnect_initial_s: float = 0.5
    reconnect_max_s: float = 8.0

    def __post_init__(self):
        for name in ('command_timeout_s', 'odom_rate_hz', 'joint_states_rate_hz', 'sonar_rate_hz',
                     'reconnect_initial_s', 'reconnect_max_s'):
            check_positive(name, getattr(self, name))
        if not 0.0 < self.posture_speed <= 1.0:
            raise ValueError(f'posture_speed must be a fraction of the maximum speed in (0, 1], '
                             f'got {self.posture_speed!r}')
        if self.reconnect_max_s < self.reconnect_initial_s:
            raise ValueError(f'reconnect_max_s must be >= reconnect_initial_s ({self.reconnect_initial_s!r}), '
                             f'got {self.reconnect_max_s!r}')
        if self.scan_source not in SCAN_SOURCES:
            raise ValueError(f'scan_source must be one of {SCAN_SOURCES}, got {self.scan_source!r}')
        for name in ('start_posture', 'shutdown_posture'):
            if not isinstance(getattr(self, name), str):
                raise ValueError(f'{name} must be a posture name or "", got {getattr(self, name)!r}')


class Backoff:
    """Reconnection delays: initial_s, doubling up to max_s; reset() after a success."""

    def __init__(self, initial_s: float, max_s: float):
        self.initial_s = check_positive('initial_s', initial_s)
        self.max_s = check_positive('max_s', max_s)
        if self.max_s < self.initial_s:
            raise ValueError(f'max_s must be >= initial_s ({initial_s!r}), got {max_s!r}')
        self._next = self.initial_s

    def next(self) -> float:
        delay = self._next
        self._next = min(2.0 * self._next, self.max_s)
        return delay

    def reset(self) -> None:
        self._next = self.initial_s


def pose_in_origin_frame(origin, pose) -> tuple[float, float, float]:
    """(x, y, yaw) of a FRAME_WORLD pose expressed in the frame of the FRAME_WORLD pose `origin`."""
    ox, oy, oyaw = origin
    x, y = rotate(np.array([pose[0] - ox, pose[1] - oy]), -oyaw)
    return float(x), float(y), float(wrap_angle(pose[2] - oyaw))


def _numbers(values, count: int, what: str) -> list:
    """NAOqi's answer as `count` floats, or NaoqiError saying what came back instead."""
    try:
        numbers = [float(value) for value in values]
    except (TypeError, ValueError):
        numbers = []
    if len(numbers) != count or not all(isfinite(number) for number in numbers):
        raise NaoqiError(f'{what} returned {values!r}, expected {count} finite numbers')
    return numbers


class _Periodic:
    """A task due every period, on a fixed grid so that a late run does not shift the rate."""

    def __init__(self, period: float, run):
        self.period, self.run = period, run
        self.due = 0.0

    def reschedule(self, now: float) -> None:
        self.due = now

    def advance(self, now: float) -> None:
        self.due += self.period * max(1, np.floor((now - self.due) / self.period) + 1)


class RobotLink:
    """The NAOqi session of the bridge, in a thread of its own (see the module docstring)."""

    def __init__(self, config: LinkConfig, listener, connect=open_session, clock=time.monotonic):
        self.config = config
        self._listener = listener
        self._connect = connect
        self._clock = clock
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._thread = None
        self._backoff = Backoff(config.reconnect_initial_s, config.reconnect_max_s)
        self._retry_at = 0.0
        self._robot = None
        self._origin = None
        self._joint_order = None
        self._body_joint_count = 0
        self._laser_opening = None
        self.failure = None
        self._head_tilted = False
        self._command = None           # (clamped velocity, receive time, sequence number)
        self._sequence = 0
        self._sent_sequence = None
        self._walking = False
        self._move_config = max_step_move_config() if config.max_step_gait else None
        self._tasks = [_Periodic(1.0 / config.odom_rate_hz, self._poll_odometry),
                       _Periodic(1.0 / config.joint_states_rate_hz, self._poll_joints)]
        if config.scan_source == 'laser_head':
            self._tasks.append(_Periodic(config.laser.scan_period, self._poll_scan))
        if config.publish_sonar:
            self._tasks.append(_Periodic(1.0 / config.sonar_rate_hz, self._poll_sonar))

    @property
    def connected(self) -> bool:
        return self._robot is not None

    def connect(self) -> None:
        """First connection and start-up, in the caller's thread; NaoqiError (NaoqiUnreachable) if it fails."""
        self._open()
        self._listener.log('info', f'connected to NAOqi at {self.config.connection.url}')

    def start(self) -> None:
        """Run the link thread (after connect())."""
        now = self._clock()
        for task in self._tasks:
            task.reschedule(now)
        self._thread = threading.Thread(target=self._run, name='naoqi_link', daemon=True)
        self._thread.start()

    def command(self, vx: float, vy: float, wz: float) -> None:
        """A /cmd_vel (base_link, m/s and rad/s): clamped to the walking limits, forwarded by the link thread."""
        for name, value in (('vx', vx), ('vy', vy), ('wz', wz)):
            if not isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
        with self._lock:
            self._sequence += 1
            self._command = (self.config.limits.clamp(vx, vy, wz), self._clock(), self._sequence)
        self._wake.set()

    def close(self) -> None:
        """Stop the thread, then stop the robot and take the configured shutdown actions (once)."""
        if self._stopping.is_set():
            return
        self._stopping.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join()
        robot, self._robot = self._robot, None
        if robot is None:
            if self._thread is not None:
                self._listener.log('error', 'shutting down without a link to NAOqi: the robot could not be told '
                                            'to stop' + (' and keeps walking at its last command' * self._walking))
            return
        try:
            robot.stop_move()
            if self.config.shutdown_posture:
                robot.go_to_posture(self.config.shutdown_posture, self.config.posture_speed)
            if self.config.rest_on_shutdown:
                robot.rest()
            if self.config.scan_source == 'laser_head':
                robot.laser_off()
            if self.config.publish_sonar:
                robot.unsubscribe_sonar(SONAR_SUBSCRIBER)
            self._listener.log('info', 'robot stopped for shutdown')
        except NaoqiError as error:
            self._listener.log('error', f'shutdown incomplete: {error}')
        finally:
            robot.close()

    # connection
    def _open(self) -> None:
        config = self.config
        robot = NaoRobot(self._connect(config.connection), config.connection)
        try:
            robot.stop_move()
            if config.wake_up_on_start:
                robot.wake_up()
                if config.start_posture:
                    robot.go_to_posture(config.start_posture, config.posture_speed)
                robot.move_init()
            robot.center_head()
            body_names = robot.body_names()
            self._joint_order = self._joint_order_of(body_names)
            self._body_joint_count = len(body_names)
            if config.scan_source == 'laser_head':
                if not robot.has_service('ALLaser'):
                    raise NaoqiError("scan_source 'laser_head' needs NAOqi's ALLaser (the NAO laser head) and this "
                                     "robot has no ALLaser service; set scan_source:=none and publish /scan "
                                     "from another laser driver")
                robot.configure_laser(*requested_opening(config.laser), *detecting_length_mm(config.laser))
                self._laser_opening = tuple(_numbers(
                    robot.memory_values([LASER_MIN_ANGLE_KEY, LASER_MAX_ANGLE_KEY]), 2, 'the laser opening'))
            if config.publish_sonar:
                robot.subscribe_sonar(SONAR_SUBSCRIBER)
            if self._origin is None:
                self._origin = _numbers(robot.robot_position(config.odom_use_sensors), 3, 'getRobotPosition')
        except BaseException:
            robot.close()
            raise
        self._robot = robot
        self._walking = False
        with self._lock:   # only commands that arrive from now on move the robot
            self._sent_sequence = self._command[2] if self._command is not None else None

    @staticmethod
    def _joint_order_of(body_names) -> np.ndarray:
        """Index into the robot's body order for each of JOINT_NAMES (the simulator's /joint_states order)."""
        missing = [name for name in JOINT_NAMES if name not in body_names]
        if missing:
            raise NaoqiError(f'the robot reports no joint {", ".join(missing)}: the bridge needs a NAO H25 '
                             f'(getBodyNames("Body") gave {list(body_names)})')
        return np.array([list(body_names).index(name) for name in JOINT_NAMES])

    def _lose(self, error: NaoqiError) -> None:
        robot, self._robot = self._robot, None
        robot.close()
        delay = self._backoff.next()
        self._retry_at = self._clock() + delay
        walking = '; the robot keeps walking at its last command until the link is back' * self._walking
        self._listener.log('error', f'lost the link to NAOqi: {error}. Stopped publishing{walking}; '
                                    f'reconnecting in {delay:.1f} s')

    def _reconnect(self) -> None:
        try:
            self._open()
        except NaoqiError as error:
            delay = self._backoff.next()
            self._retry_at = self._clock() + delay
            self._listener.log('warn', f'reconnection failed: {error}; next attempt in {delay:.1f} s')
            return
        self._backoff.reset()
        now = self._clock()
        for task in self._tasks:
            task.reschedule(now)
        self._listener.log('info', f'reconnected to NAOqi at {self.config.connection.url}: walk stopped, '
                                   f'publishing again')

    # the link thread
    def _run(self) -> None:
        """The loop; an unexpected error ends it after stopping the walk, and is kept in self.failure for the node."""
        try:
            self._loop()
        except Exception as error:
            self._listener.log('error', f'the NAOqi link thread failed: {error!r}; stopping the walk')
            if self._robot is not None:
                try:
                    self._robot.stop_move()
                except NaoqiError as stop_error:
                    self._listener.log('error', f'could not stop the walk: {stop_error}')
            self.failure = error

    def _loop(self) -> None:
        while not self._stopping.is_set():
            self._wake.clear()
            if self._robot is None:
                if self._clock() >= self._retry_at:
                    self._reconnect()
                if self._robot is None:
                    self._wake.wait(max(0.0, self._retry_at - self._clock()))
                continue
            try:
                self._forward_command()
                for task in self._tasks:
                    now = self._clock()
                    if now >= task.due:
                        task.run()
                        task.advance(now)
            except NaoqiError as error:
                self._lose(error)
                continue
            self._wake.wait(max(0.0, self._next_deadline() - self._clock()))

    def _next_deadline(self) -> float:
        deadline = min(task.due for task in self._tasks)
        with self._lock:
            command = self._command
        if self._walking and command is not None:
            deadline = min(deadline, command[1] + self.config.command_timeout_s)
        return deadline

    def _forward_command(self) -> None:
        with self._lock:
            command = self._command
        if command is None:
            return
        velocity, received_at, sequence = command
        fresh = self._clock() - received_at <= self.config.command_timeout_s
        if fresh and np.any(velocity != 0.0):
            if sequence != self._sent_sequence:
                self._robot.move(*velocity, self._move_config)
                self._sent_sequence = sequence
                self._walking = True
        elif self._walking:
            self._robot.stop_move()
            self._walking = False
            if not fresh:
                self._listener.log('warn', f'no /cmd_vel for {self.config.command_timeout_s:g} s: walk stopped')

    def _poll_odometry(self) -> None:
        robot, config = self._robot, self.config
        world = _numbers(robot.robot_position(config.odom_use_sensors), 3, 'getRobotPosition')
        velocity = _numbers(robot.robot_velocity(), 3, 'getRobotVelocity')
        self._listener.odometry(pose_in_origin_frame(self._origin, world), tuple(velocity))

    def _poll_joints(self) -> None:
        angles = np.array(_numbers(self._robot.body_angles(), self._body_joint_count, 'getAngles("Body")'))
        self._listener.joint_state(JOINT_NAMES, angles[self._joint_order])

    def _poll_scan(self) -> None:
        robot = self._robot
        head_yaw, head_pitch = _numbers(robot.head_angles(), 2, 'getAngles(Head)')
        tilted = abs(head_pitch) > HEAD_LEVEL_TOLERANCE_RAD
        if tilted != self._head_tilted:
            self._head_tilted = tilted
            self._listener.log('warn' if tilted else 'info',
                               f'HeadPitch is {head_pitch:+.2f} rad: the scan plane is tilted' if tilted
                               else 'head level again: the scan plane is horizontal')
        try:
            ranges = laser_head_ranges(robot.memory_value(LASER_VALUE_KEY), self.config.laser,
                                       self._laser_opening, head_yaw)
        except ValueError as error:
            raise NaoqiError(f'{LASER_VALUE_KEY} is not a laser-head array: {error}') from None
        self._listener.scan(ranges)

    def _poll_sonar(self) -> None:
        left, right = _numbers(self._robot.memory_values(SONAR_KEYS), 2, 'the sonar keys')
        self._listener.sonar(left, right)
