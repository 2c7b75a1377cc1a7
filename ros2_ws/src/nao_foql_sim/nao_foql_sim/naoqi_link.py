"""The bridge's link to a real NAO: start-up, polling, the /cmd_vel watchdog, faults and reconnection.

One thread owns the NAOqi session, so a robot that answers slowly (or not at
all) never blocks the ROS executor. Its calls are pipelined: every read that
is due goes out at once and the thread waits for whichever answers first, so
over Wi-Fi a cycle costs one round trip rather than one per read, and a new
velocity command goes out while sensor replies are still on their way. The
results go to a listener (the ROS node), which only turns them into messages;
each carries acquired_at, the link clock's estimate of when the robot read it
(the midpoint of the call's round trip, naoqi_client.Call):

    listener.odometry((x, y, yaw), (vx, vy, wz), acquired_at)   # odom frame, base_link twist
    listener.joint_state(names, positions, acquired_at)         # JOINT_NAMES order, as the simulator
    listener.scan(ranges, acquired_at)                          # LaserSpec beam order (naoqi_laser.py)
    listener.sonar(left_m, right_m, acquired_at)
    listener.log(level, message)                                # 'info' | 'warn' | 'error'

Safety rules it keeps:
- a command older than command_timeout_s, or a zero command, stops the
  walk (ALMotion.stopMove) once; ALMotion.move itself has no timeout;
- the robot is woken and stood up only at the first connection and only
  with wake_up_on_start, or when asked (wake_up(), the node's /nao/wake_up).
  Every reconnection only stops the walk and switches the sensors on again.
  A robot that is resting (robotIsWakeUp() false: the chest button, rest(),
  the fall manager after a fall) is never woken by the bridge: it says so and
  holds every command;
- a sensor that answers with an error or with a malformed value (a missing
  ALMemory key, a laser head that returns nothing for LASER_QUIET_S) is a
  sensor fault, not a lost link: that topic is not published, the walk is
  stopped and commands are held until the sensor reads again;
- every (re)connection starts with stopMove, and only commands received
  after a connection, a wake-up or a fault's end move the robot;
- while the link is down nothing is published (consumers see stale topics
  rather than made-up data) and reconnection is retried with exponential
  back-off;
- every cycle writes a counter to ALMemory HEARTBEAT_KEY, so a watchdog on the
  robot (robot/nao_foql_watchdog.py) can stop a walk the bridge can no longer
  reach;
- close() stops the walk and, if configured, goes to a posture and rests.

`odom` is the torso's pose at the first connection, as in the simulator:
NAOqi's FRAME_WORLD pose of that moment is subtracted from every later one.
The origin survives reconnections (NAOqi keeps its world frame while it
runs; a NAOqi restart resets it and would shift `odom`). The twist is derived
from the torso poses of the last TWIST_WINDOW_S, turned into base_link:
getRobotVelocity is documented as a world-frame velocity, so it is not used.
"""
from collections import deque
from concurrent.futures import Future
from dataclasses import dataclass, field
from math import isfinite
import threading
import time

import numpy as np

from nao_foql_sim.gait import STEP_PERIOD_S
from nao_foql_sim.laser import LaserSpec
from nao_foql_sim.naoqi_client import (
    HEAD_ANGLE_KEYS, LASER_ENABLE_KEY, LASER_MAX_ANGLE_KEY, LASER_MIN_ANGLE_KEY, LASER_VALUE_KEY, SONAR_KEYS,
    ConnectionSettings, NaoqiError, NaoqiRemoteError, NaoRobot, max_step_move_config, open_session)
from nao_foql_sim.naoqi_laser import MISSING_BEAM_VALUES, detecting_length_mm, laser_head_ranges, requested_opening
from nao_foql_sim.robot_model import JOINT_NAMES
from nao_foql_sim.walker import WalkLimits, rotate, wrap_angle

SCAN_SOURCES = ('laser_head', 'none')
"""laser_head: NAOqi's ALLaser; none: no /scan from the bridge (another driver publishes it)."""

SONAR_SUBSCRIBER = 'nao_bridge'
HEAD_LEVEL_TOLERANCE_RAD = 0.05
"""HeadPitch beyond this tilts the scan plane: the bridge says so (it cannot correct a tilted plane)."""

HEARTBEAT_KEY = 'NaoFoql/Bridge/Heartbeat'
"""ALMemory key the bridge increments every heartbeat period; the on-robot watchdog watches it."""

WATCHDOG_SERVICE = 'NaoFoqlWatchdog'
"""The NAOqi service robot/nao_foql_watchdog.py registers on the robot."""

LASER_QUIET_S = 1.0
"""A laser head with no return for this long is not scanning (start-up refuses it; later it is a sensor fault)."""

AWAKE_CHECK_PERIOD_S = 0.5
"""How often robotIsWakeUp() is asked: a fall or the chest button is noticed within this."""

TWIST_WINDOW_S = 0.2
"""The twist is the motion over the torso poses of about this long: one 50 ms pair is mostly stamp jitter."""

FOOT_SEPARATION_M = 0.10
"""Nominal distance between NAO's feet: MaxStepY minus this is the sideways step (walker.py)."""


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
    heartbeat_rate_hz: float = 10.0
    scan_source: str = 'laser_head'
    missing_beam_value: str = 'nan'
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
                     'heartbeat_rate_hz', 'reconnect_initial_s', 'reconnect_max_s'):
            check_positive(name, getattr(self, name))
        if not 0.0 < self.posture_speed <= 1.0:
            raise ValueError(f'posture_speed must be a fraction of the maximum speed in (0, 1], '
                             f'got {self.posture_speed!r}')
        if self.reconnect_max_s < self.reconnect_initial_s:
            raise ValueError(f'reconnect_max_s must be >= reconnect_initial_s ({self.reconnect_initial_s!r}), '
                             f'got {self.reconnect_max_s!r}')
        if self.scan_source not in SCAN_SOURCES:
            raise ValueError(f'scan_source must be one of {SCAN_SOURCES}, got {self.scan_source!r}')
        if self.missing_beam_value not in MISSING_BEAM_VALUES:
            raise ValueError(f'missing_beam_value must be one of {tuple(MISSING_BEAM_VALUES)}, '
                             f'got {self.missing_beam_value!r}')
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


def body_twist(previous, current, dt: float) -> tuple[float, float, float]:
    """(vx, vy, wz) in the body frame between two planar poses dt apart, turned at the mean heading."""
    turn = wrap_angle(current[2] - previous[2])
    vx, vy = rotate(np.array([current[0] - previous[0], current[1] - previous[1]]) / dt,
                    -(previous[2] + 0.5 * turn))
    return float(vx), float(vy), float(turn / dt)


def robot_walk_limits(requested: WalkLimits, maxima: dict) -> tuple[WalkLimits, list]:
    """The limits the robot's step maxima allow (one step per STEP_PERIOD_S), and what they cut from `requested`.

    A forward step of MaxStepX every STEP_PERIOD_S; sideways and turning move
    every second step only (walker.py). Backward steps are capped by the
    forward ceiling, the move config having no separate maximum for them.
    """
    ceilings = {'max_forward': maxima['MaxStepX'] / STEP_PERIOD_S,
                'max_sideways': max(maxima['MaxStepY'] - FOOT_SEPARATION_M, 0.0) / (2.0 * STEP_PERIOD_S),
                'max_turn': maxima['MaxStepTheta'] / (2.0 * STEP_PERIOD_S)}
    ceilings['max_backward'] = ceilings['max_forward']
    capped = {name: min(getattr(requested, name), ceiling) for name, ceiling in ceilings.items()}
    cut = [(name, getattr(requested, name), ceilings[name]) for name in ceilings
           if getattr(requested, name) > ceilings[name] + 1e-9]
    if not all(value > 0.0 for value in capped.values()):
        raise NaoqiError(f'the robot\'s getMoveConfig("Max") {maxima} allows no walking at all')
    return WalkLimits(**capped), cut


class SensorFault(Exception):
    """A sensor answered, but with something the bridge cannot use: it is faulty, the link is not lost."""


def _numbers(values, count: int, what: str) -> list:
    """NAOqi's answer as `count` finite floats, or SensorFault saying what came back instead."""
    try:
        numbers = [float(value) for value in values]
    except (TypeError, ValueError):
        numbers = []
    if len(numbers) != count or not all(isfinite(number) for number in numbers):
        raise SensorFault(f'{what} returned {values!r:.120}, expected {count} finite numbers')
    return numbers


def _has_return(points) -> bool:
    try:
        return any(float(row[0]) > 0.0 for row in points)
    except (TypeError, ValueError, IndexError):
        return False


class _Task:
    """A read due every period, on a fixed grid so that a late run does not shift the rate.

    start(on_done) sends its call(s) and returns them; finish(calls) turns the
    answers into a listener call (SensorFault or NaoqiRemoteError: the sensor
    is faulty). One call per task is in flight at a time, so a slow link lowers
    the rate rather than piling calls up.
    """

    def __init__(self, sensor: str, period: float, start, finish):
        self.sensor, self.period, self.start, self.finish = sensor, period, start, finish
        self.due = 0.0
        self.in_flight = None

    def reschedule(self, now: float) -> None:
        self.due, self.in_flight = now, None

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
        self._origin = None            # set by the first successful connection (with its wake-up)
        self._joint_order = None
        self._body_joint_count = 0
        self._laser_opening = None
        self._last_return_at = None
        self._torso_history = deque()  # (acquired_at, FRAME_WORLD (x, y, yaw)) over TWIST_WINDOW_S
        self.failure = None
        self._head_tilted = False
        self._command = None           # (raw velocity, receive time, sequence number)
        self._sequence = 0
        self._sent_sequence = None
        self._walking = False
        self._motion_call = None       # the move or stopMove in flight
        self._limits = config.limits
        self._move_config = None
        self._resting = False
        self._woken_at = -np.inf       # an awake check sent before a wake-up answers for the time before it
        self._faults = {}              # sensor -> reason
        self._held_reported = False
        self._heartbeat = 0
        self._wake_up_requests = []
        self._tasks = [_Task('odometry', 1.0 / config.odom_rate_hz, self._start_odometry, self._finish_odometry),
                       _Task('joints', 1.0 / config.joint_states_rate_hz, self._start_joints, self._finish_joints),
                       _Task('motion state', AWAKE_CHECK_PERIOD_S, self._start_awake, self._finish_awake),
                       _Task('heartbeat', 1.0 / config.heartbeat_rate_hz, self._start_heartbeat,
                             lambda calls: calls[0].result())]
        if config.scan_source == 'laser_head':
            self._tasks.append(_Task('scan', config.laser.scan_period, self._start_scan, self._finish_scan))
        if config.publish_sonar:
            self._tasks.append(_Task('sonar', 1.0 / config.sonar_rate_hz, self._start_sonar, self._finish_sonar))

    def clock(self) -> float:
        """The link's clock (time.monotonic by default): acquired_at is on it."""
        return self._clock()

    @property
    def connected(self) -> bool:
        return self._robot is not None

    def connect(self) -> None:
        """First connection and start-up, in the caller's thread; NaoqiError (NaoqiUnreachable) if it fails."""
        self._open()
        self._listener.log('info', f'connected to NAOqi at {self.config.connection.url}')
        if self._robot.has_service(WATCHDOG_SERVICE):
            self._listener.log('info', f'the on-robot watchdog ({WATCHDOG_SERVICE}) runs: it stops the walk if '
                                       f'the heartbeat from this bridge stops')
        else:
            self._listener.log('warn', f'no on-robot watchdog ({WATCHDOG_SERVICE}) on the robot: if the link dies '
                                       f'mid-walk the robot keeps walking at its last command. Deploy '
                                       f'robot/nao_foql_watchdog.py (docs/nao_bridge.md)')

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
            self._command = ((float(vx), float(vy), float(wz)), self._clock(), self._sequence)
        self._wake.set()

    def wake_up(self, timeout_s: float) -> tuple[bool, str]:
        """Wake the robot and stand it up (wakeUp, start_posture, moveInit), in the link thread: (ok, message)."""
        request = Future()
        with self._lock:
            self._wake_up_requests.append(request)
        self._wake.set()
        try:
            return request.result(timeout=timeout_s)
        except TimeoutError:
            return False, f'the wake-up did not finish within {timeout_s:g} s'

    def close(self) -> None:
        """Stop the thread, then stop the robot and take the configured shutdown actions (once)."""
        if self._stopping.is_set():
            return
        self._stopping.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join()
        self._answer_wake_ups(False, 'the bridge is shutting down')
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
        """Connect; the first time also wake the robot (wake_up_on_start) and check the laser head."""
        config = self.config
        robot = NaoRobot(self._connect(config.connection), config.connection, self._clock)
        first = self._origin is None
        try:
            robot.stop_move()
            if first:   # a reconnection moves nothing: it stops the walk and switches the sensors on
                if config.wake_up_on_start:
                    self._stand_up(robot)
                robot.center_head()
            body_names = robot.body_names()
            self._joint_order = self._joint_order_of(body_names)
            self._body_joint_count = len(body_names)
            self._set_limits(robot.step_maxima())
            faults = {}
            if config.scan_source == 'laser_head':
                if not robot.has_service('ALLaser'):
                    raise NaoqiError("scan_source 'laser_head' needs NAOqi's ALLaser (the NAO laser head) and this "
                                     "robot has no ALLaser service; set scan_source:=none and publish /scan "
                                     "from another laser driver")
                robot.configure_laser(*requested_opening(config.laser), *detecting_length_mm(config.laser))
                try:
                    if first:
                        self._check_laser_head(robot)
                    self._laser_opening = tuple(_numbers(
                        robot.memory_values([LASER_MIN_ANGLE_KEY, LASER_MAX_ANGLE_KEY]), 2, 'the laser opening'))
                except (NaoqiRemoteError, SensorFault) as error:
                    if first:
                        raise NaoqiError(str(error)) from None
                    self._laser_opening = None
                    faults['scan'] = str(error)
            if config.publish_sonar:
                robot.subscribe_sonar(SONAR_SUBSCRIBER)
            torso = self._planar(robot.torso_pose(config.odom_use_sensors))
            awake = robot.is_awake()
        except SensorFault as error:
            robot.close()
            raise NaoqiError(str(error)) from None
        except BaseException:
            robot.close()
            raise
        self._robot = robot
        if first:
            self._origin = torso
        self._walking, self._motion_call = False, None
        self._torso_history.clear()
        self._last_return_at = self._clock()
        self._faults = {}
        for sensor, reason in faults.items():
            self._fault(sensor, reason)
        self._set_resting(not awake, 'at connection')
        with self._lock:   # only commands that arrive from now on move the robot
            self._sent_sequence = self._command[2] if self._command is not None else None

    def _stand_up(self, robot) -> None:
        robot.wake_up()
        if self.config.start_posture:
            robot.go_to_posture(self.config.start_posture, self.config.posture_speed)
        robot.move_init()

    def _check_laser_head(self, robot) -> None:
        """ALLaser exists on robots without a laser head: its keys, its switch and a first return must be there."""
        try:
            robot.memory_value(LASER_VALUE_KEY)
        except NaoqiRemoteError:
            raise NaoqiError(f'the robot has the ALLaser service but no {LASER_VALUE_KEY} in ALMemory: ALLaser never '
                             f'reached a laser head (no Hokuyo URG on its serial port). Fit and connect the NAO laser '
                             f'head, or set scan_source:=none and publish /scan from another driver') from None
        if not robot.memory_value(LASER_ENABLE_KEY):
            raise NaoqiError(f'{LASER_ENABLE_KEY} is false after ALLaser.laserON: the laser head is switched off '
                             f'and will not scan')
        deadline = self._clock() + LASER_QUIET_S
        while not _has_return(robot.memory_value(LASER_VALUE_KEY)):
            if self._clock() >= deadline:
                raise NaoqiError(f'no return from the laser head within {LASER_QUIET_S:g} s ({LASER_VALUE_KEY} holds '
                                 f'only padding): the head is not scanning. Check the laser head, or set '
                                 f'scan_source:=none')
            time.sleep(0.05)

    def _set_limits(self, maxima: dict) -> None:
        self._limits, cut = robot_walk_limits(self.config.limits, maxima)
        self._move_config = max_step_move_config(maxima) if self.config.max_step_gait else None
        names = {'max_forward': 'max_forward_mps', 'max_backward': 'max_backward_mps',
                 'max_sideways': 'max_lateral_mps', 'max_turn': 'max_yaw_rate_rps'}
        for name, requested, ceiling in cut:
            unit = 'rad/s' if name == 'max_turn' else 'm/s'
            self._listener.log('warn', f'{names[name]} {requested:g} {unit} is beyond what the robot allows '
                                       f'({ceiling:.3g} {unit} from its getMoveConfig("Max") {maxima}): '
                                       f'commands are clamped to {ceiling:.3g} {unit}')

    @staticmethod
    def _planar(torso) -> list:
        x, y, _, _, _, yaw = _numbers(torso, 6, 'getPosition("Torso")')
        return [x, y, yaw]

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
                                   f'publishing again (the robot was not woken or stood up)')

    # what holds the robot still
    def _set_resting(self, resting: bool, when: str) -> None:
        if resting == self._resting:
            return
        self._resting = resting
        if resting:
            self._walking = False   # a rested robot does not walk
            self._listener.log('error', f'the robot is resting ({when}: the chest button, rest() or a fall): the '
                                        f'bridge does not wake a robot someone rested, and commands are held. Call '
                                        f'/nao/wake_up (std_srvs/Trigger) to wake it and stand it up')
        else:
            self._listener.log('info', 'the robot is awake again: commands received from now on move it')
            self._hold_until_new_command()

    def _fault(self, sensor: str, reason: str) -> None:
        if sensor not in self._faults:
            self._listener.log('error', f'sensor fault: {sensor}: {reason}; {sensor} is not published, the walk is '
                                        f'stopped and commands are held until it reads again')
            self._wake.set()   # round the loop at once: _forward_command stops the walk
        self._faults[sensor] = reason

    def _clear_fault(self, sensor: str) -> None:
        if self._faults.pop(sensor, None) is not None:
            self._listener.log('info', f'{sensor} reads again' + ('' if self._faults else
                                                                  ': commands received from now on move the robot'))
            if not self._faults:
                self._hold_until_new_command()

    def _hold_until_new_command(self) -> None:
        with self._lock:
            self._sent_sequence = self._command[2] if self._command is not None else None

    def _held_because(self) -> str:
        if self._resting:
            return 'the robot is resting (call /nao/wake_up)'
        if self._faults:
            return 'sensor fault: ' + ', '.join(sorted(self._faults))
        return ''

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
                self._answer_wake_ups(False, 'no link to NAOqi: the robot cannot be woken now')
                if self._clock() >= self._retry_at:
                    self._reconnect()
                if self._robot is None:
                    self._wake.wait(max(0.0, self._retry_at - self._clock()))
                continue
            try:
                self._serve_wake_ups()
                self._forward_command()
                self._start_due()
                self._finish_answered()
            except NaoqiError as error:
                self._lose(error)
                continue
            self._wake.wait(max(0.0, self._next_deadline() - self._clock()))

    def _answer_wake_ups(self, ok: bool, message: str) -> None:
        with self._lock:
            requests, self._wake_up_requests = self._wake_up_requests, []
        for request in requests:
            request.set_result((ok, message))

    def _serve_wake_ups(self) -> None:
        with self._lock:
            if not self._wake_up_requests:
                return
        self._settle_motion_call(wait=True)
        try:
            self._stand_up(self._robot)
        except NaoqiRemoteError as error:
            self._answer_wake_ups(False, f'the robot refused: {error}')
            return
        except NaoqiError as error:
            self._answer_wake_ups(False, f'the link failed during the wake-up: {error}')
            raise
        self._resting, self._woken_at = False, self._clock()
        self._hold_until_new_command()
        posture = f', {self.config.start_posture}' if self.config.start_posture else ''
        self._listener.log('info', f'woken on request: wakeUp{posture}, moveInit; commands from now on move it')
        self._answer_wake_ups(True, f'the robot is awake and standing (wakeUp{posture}, moveInit)')

    def _next_deadline(self) -> float:
        deadlines = [task.in_flight[0].deadline if task.in_flight else task.due for task in self._tasks]
        if self._motion_call is not None:
            deadlines.append(self._motion_call.deadline)
        with self._lock:
            command = self._command
        if self._walking and command is not None:
            deadlines.append(command[1] + self.config.command_timeout_s)
        return min(deadlines)

    def _start_due(self) -> None:
        now = self._clock()
        for task in self._tasks:
            if task.in_flight is None and now >= task.due:
                task.in_flight = task.start(self._wake.set)
                task.advance(now)

    def _finish_answered(self) -> None:
        """Hand every answered read to its task; an overdue one raises NaoqiError (the link is lost)."""
        now = self._clock()
        for task in self._tasks:
            calls = task.in_flight
            if calls is None or not (all(call.done() for call in calls) or now >= calls[0].deadline):
                continue
            task.in_flight = None
            try:
                task.finish(calls)
            except (NaoqiRemoteError, SensorFault) as error:
                self._fault(task.sensor, str(error))
            else:
                self._clear_fault(task.sensor)

    def _settle_motion_call(self, wait: bool) -> bool:
        """True when no move/stopMove is in flight (its failure raises: the link is lost)."""
        call = self._motion_call
        if call is None:
            return True
        if not (wait or call.done()):
            return False
        self._motion_call = None
        try:
            call.result()
        except NaoqiRemoteError as error:
            raise NaoqiError(f'{error} (the robot refused a motion command)') from None
        return True

    def _forward_command(self) -> None:
        if not self._settle_motion_call(wait=False):
            return   # one motion call at a time, in order; the newest command goes out when it is answered
        with self._lock:
            command = self._command
        if command is None:
            return
        raw, received_at, sequence = command
        velocity = self._limits.clamp(*raw)
        fresh = self._clock() - received_at <= self.config.command_timeout_s
        held = self._held_because()
        if fresh and np.any(velocity != 0.0) and not held:
            self._held_reported = False
            if sequence != self._sent_sequence:
                self._motion_call = self._robot.start_move(*velocity, self._move_config, on_done=self._wake.set)
                self._sent_sequence = sequence
                self._walking = True
            return
        if fresh and np.any(velocity != 0.0) and not self._held_reported and sequence != self._sent_sequence:
            self._held_reported = True
            self._listener.log('warn', f'commands are held: {held}')
        if self._walking:
            self._motion_call = self._robot.start_stop_move(on_done=self._wake.set)
            self._walking = False
            if not fresh:
                self._listener.log('warn', f'no /cmd_vel for {self.config.command_timeout_s:g} s: walk stopped')

    # the reads: start sends, finish publishes
    def _start_odometry(self, on_done):
        return [self._robot.start_torso_pose(self.config.odom_use_sensors, on_done)]

    def _finish_odometry(self, calls) -> None:
        call, = calls
        world = self._planar(call.result())
        history = self._torso_history
        if history and call.acquired_at <= history[-1][0]:
            return   # not newer than the last sample: no twist can come of it
        while len(history) > 1 and call.acquired_at - history[1][0] >= TWIST_WINDOW_S:
            history.popleft()
        twist = body_twist(history[0][1], world, call.acquired_at - history[0][0]) if history else (0.0, 0.0, 0.0)
        history.append((call.acquired_at, world))
        self._listener.odometry(pose_in_origin_frame(self._origin, world), twist, call.acquired_at)

    def _start_joints(self, on_done):
        return [self._robot.start_body_angles(on_done)]

    def _finish_joints(self, calls) -> None:
        call, = calls
        angles = np.array(_numbers(call.result(), self._body_joint_count, 'getAngles("Body")'))
        self._listener.joint_state(JOINT_NAMES, angles[self._joint_order], call.acquired_at)

    def _start_awake(self, on_done):
        return [self._robot.start_is_awake(on_done)]

    def _finish_awake(self, calls) -> None:
        awake = calls[0].result()
        if calls[0].sent_at > self._woken_at:
            self._set_resting(not awake, 'while connected')

    def _start_heartbeat(self, on_done):
        self._heartbeat += 1
        return [self._robot.start_insert(HEARTBEAT_KEY, self._heartbeat, on_done)]

    def _start_scan(self, on_done):
        keys = [LASER_VALUE_KEY, *HEAD_ANGLE_KEYS]
        if self._laser_opening is None:
            keys += [LASER_MIN_ANGLE_KEY, LASER_MAX_ANGLE_KEY]
        return [self._robot.start_memory_values(keys, on_done)]

    def _finish_scan(self, calls) -> None:
        call, = calls
        values = list(call.result())
        if len(values) not in (3, 5):
            raise SensorFault(f'getListData of the laser keys returned {len(values)} values, expected 3 or 5')
        if self._laser_opening is None:
            self._laser_opening = tuple(_numbers(values[3:], 2, 'the laser opening'))
        points = values[0]
        head_yaw, head_pitch = _numbers(values[1:3], 2, 'the head angles')
        tilted = abs(head_pitch) > HEAD_LEVEL_TOLERANCE_RAD
        if tilted != self._head_tilted:
            self._head_tilted = tilted
            self._listener.log('warn' if tilted else 'info',
                               f'HeadPitch is {head_pitch:+.2f} rad: the scan plane is tilted' if tilted
                               else 'head level again: the scan plane is horizontal')
        try:
            ranges = laser_head_ranges(points, self.config.laser, self._laser_opening, head_yaw,
                                       missing=MISSING_BEAM_VALUES[self.config.missing_beam_value])
        except ValueError as error:
            raise SensorFault(f'{LASER_VALUE_KEY} is not a laser-head array: {error}') from None
        if _has_return(points):
            self._last_return_at = call.acquired_at
        elif call.acquired_at - self._last_return_at >= LASER_QUIET_S:
            raise SensorFault(f'no return from the laser head for {LASER_QUIET_S:g} s (only padding rows)')
        self._listener.scan(ranges, call.acquired_at)

    def _start_sonar(self, on_done):
        return [self._robot.start_memory_values(SONAR_KEYS, on_done)]

    def _finish_sonar(self, calls) -> None:
        call, = calls
        left, right = _numbers(call.result(), 2, 'the sonar keys')
        self._listener.sonar(left, right, call.acquired_at)
