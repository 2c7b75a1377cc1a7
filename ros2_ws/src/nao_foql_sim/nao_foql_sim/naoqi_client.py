"""The bridge's side of NAOqi: a libqi session with a timeout and the robot calls it makes.

libqi (PyPI `qi`) would otherwise block forever on a robot that stopped
answering (Wi-Fi gone, NAOqi hung): every call here is made asynchronously and
waited for with a timeout, so a dead link surfaces as NaoqiError within
seconds and the bridge can stop publishing and reconnect.

Method names and signatures are NAOqi's own, as published by Aldebaran's
generated proxies (github.com/aldebaran/jnaoqi, ALMotion/ALRobotPosture/
ALMemory/ALLaser/ALSonar.java, NAOqi 2.1) and used by the ROS driver
(github.com/ros-naoqi/naoqi_driver, src/converters/*.cpp):
ALMotion.wakeUp(), rest(), moveInit(), move(x, y, theta, moveConfig) in m/s
and rad/s in FRAME_ROBOT, stopMove(), setAngles(names, angles, speed),
getPosition(name, space, useSensors) -> [x, y, z, wx, wy, wz] (space 1 =
FRAME_WORLD), getMoveConfig(name) ->
[[key, value], ...], robotIsWakeUp(), getBodyNames("Body"),
getAngles("Body", useSensors); ALRobotPosture.goToPosture(name, speed) -> bool;
ALMemory.getData(key), getListData(keys), insertData(key, value);
ALLaser.laserON(), laserOFF(), setOpeningAngle(min_rad, max_rad),
setDetectingLength(min_mm, max_mm); ALSonar.subscribe(name), unsubscribe(name).

A call either answers, or fails in one of two ways the bridge must tell
apart: the robot answered with an error (a missing ALMemory key, a refused
argument: NaoqiRemoteError, the link is fine) or the link is gone (no answer
in time, socket closed: NaoqiError).
"""
from dataclasses import dataclass
from math import isfinite
import threading
import time

import qi

DEFAULT_PORT = 9559
"""NAOqi's plain-TCP port; NAOqi 2.9 takes authenticated connections on tcps port 9503."""

FRAME_WORLD = 1
"""ALMotion's space constant for the world frame (FRAME_TORSO 0, FRAME_WORLD 1, FRAME_ROBOT 2)."""

MOVE_CONFIG_STEP_KEYS = ('MaxStepX', 'MaxStepY', 'MaxStepTheta')

SONAR_KEYS = ('Device/SubDeviceList/US/Left/Sensor/Value', 'Device/SubDeviceList/US/Right/Sensor/Value')
"""NAO's sonar ranges in metres (naoqi_driver src/converters/sonar.cpp)."""

HEAD_ANGLE_KEYS = ('Device/SubDeviceList/HeadYaw/Position/Sensor/Value',
                   'Device/SubDeviceList/HeadPitch/Position/Sensor/Value')
"""Measured head joint angles (rad), read in the same getListData as the laser array they turn."""

LASER_VALUE_KEY = 'Device/Laser/Value'
LASER_MIN_ANGLE_KEY = 'Device/Laser/MinAngle'
LASER_MAX_ANGLE_KEY = 'Device/Laser/MaxAngle'
LASER_ENABLE_KEY = 'Device/Laser/LaserEnable'
"""ALLaser's keys: Value, MinAngle and MaxAngle exist only once its thread reached the URG; laserON sets LaserEnable."""

_quiet = False


class NaoqiError(RuntimeError):
    """A NAOqi call failed or did not answer in time: the link is considered lost."""


class NaoqiRemoteError(NaoqiError):
    """The robot answered with an error (e.g. an ALMemory key that does not exist): the link itself is up."""


class NaoqiUnreachable(NaoqiError):
    """No session could be opened to the robot within the connection timeout."""


@dataclass(frozen=True)
class ConnectionSettings:
    """Where the robot is, how to log in (NAOqi 2.9 only) and how long to wait for it."""

    ip: str
    port: int = DEFAULT_PORT
    user: str = ''
    password: str = ''
    connect_timeout_s: float = 5.0
    call_timeout_s: float = 2.0
    motion_timeout_s: float = 30.0

    def __post_init__(self):
        if not isinstance(self.ip, str) or not self.ip.strip():
            raise ValueError(f"nao_ip must be the robot's address (IP or host name), got {self.ip!r}")
        if isinstance(self.port, bool) or not isinstance(self.port, int) or not 0 < self.port < 65536:
            raise ValueError(f'nao_port must be an integer in 1-65535, got {self.port!r}')
        if self.password and not self.user:
            raise ValueError('nao_password is set but nao_user is empty: NAOqi 2.9 needs both')
        for name in ('connect_timeout_s', 'call_timeout_s', 'motion_timeout_s'):
            value = getattr(self, name)
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a number > 0 s, got {value!r}')

    @property
    def url(self) -> str:
        """tcp:// for NAOqi up to 2.8; with credentials tcps:// (NAOqi 2.9 accepts logins only over TLS)."""
        scheme = 'tcps' if self.user else 'tcp'
        return f'{scheme}://{self.ip}:{self.port}'


class _Authenticator:
    """libqi's client authenticator protocol: initialAuthData() with the keys 'user' and 'token'."""

    def __init__(self, user: str, password: str):
        self._data = {'user': user, 'token': password}

    def initialAuthData(self):
        return self._data


class _AuthenticatorFactory:
    def __init__(self, user: str, password: str):
        self._user, self._password = user, password

    def newAuthenticator(self):
        return _Authenticator(self._user, self._password)


def silence_libqi() -> None:
    """libqi logs to stdout at info level; it must be told before the first Session (PLATFORM.md)."""
    global _quiet
    if not _quiet:
        qi.logging.setLevel(qi.logging.ERROR)
        _quiet = True


def open_session(settings: ConnectionSettings) -> 'qi.Session':
    """A connected qi.Session, or NaoqiUnreachable saying where and why within connect_timeout_s."""
    silence_libqi()
    session = qi.Session()
    if settings.user:
        session.setClientAuthenticatorFactory(_AuthenticatorFactory(settings.user, settings.password))
    connecting = session.connect(settings.url, _async=True)
    try:
        connecting.value(round(settings.connect_timeout_s * 1000))
    except RuntimeError as error:
        session.close()
        reason = str(error).strip()
        if 'timeout' in reason.lower():
            reason = f'no answer within {settings.connect_timeout_s:g} s'
        raise NaoqiUnreachable(f'NAOqi at {settings.url} is unreachable: {reason} '
                               f'(check nao_ip, nao_port, the network and that NAOqi is running)') from None
    return session


def step_maxima(move_config) -> dict:
    """MaxStepX/Y/Theta from ALMotion.getMoveConfig("Max") ([[key, value], ...]); NaoqiError if one is missing."""
    try:
        config = {str(key): float(value) for key, value in move_config}
    except (TypeError, ValueError):
        config = {}
    missing = [key for key in MOVE_CONFIG_STEP_KEYS if not (key in config and isfinite(config[key])
                                                            and config[key] > 0.0)]
    if missing:
        raise NaoqiError(f'getMoveConfig("Max") gave {move_config!r}: no positive {", ".join(missing)}')
    return {key: config[key] for key in MOVE_CONFIG_STEP_KEYS}


def max_step_move_config(maxima: dict) -> list:
    """ALMotion move config with the robot's largest steps (its getMoveConfig("Max")).

    With NAOqi's default gait (MaxStepX 0.04 m) NAO walks about 0.1 m/s; the
    limits the controller and the simulator use (0.16 m/s forward, walker.py)
    need the maxima.
    """
    return [[key, maxima[key]] for key in MOVE_CONFIG_STEP_KEYS]


class Call:
    """One NAOqi call in flight: its answer, when it was sent and when it was answered (link clock).

    The robot read what it returns somewhere between sending and answering;
    with a symmetric link the midpoint of the two is the best estimate
    (acquired_at), which is what the bridge stamps its messages with.
    """

    def __init__(self, future, what: str, timeout_s: float, session, clock, on_done=None):
        self.what, self._future, self._session, self._clock = what, future, session, clock
        self.sent_at = clock()
        self.deadline = self.sent_at + timeout_s
        self._timeout_s = timeout_s
        self._answered = threading.Event()
        self.answered_at = None

        def answered(_future):
            self.answered_at = clock()
            self._answered.set()
            if on_done is not None:
                on_done()

        future.addCallback(answered)

    def done(self) -> bool:
        return self._answered.is_set()

    @property
    def acquired_at(self) -> float:
        return 0.5 * (self.sent_at + (self.answered_at if self.answered_at is not None else self._clock()))

    def result(self):
        """The answer, waiting until the deadline; NaoqiRemoteError or NaoqiError (see the module docstring)."""
        remaining_ms = max(0, round((self.deadline - self._clock()) * 1000))
        try:
            value = self._future.value(remaining_ms)
        except RuntimeError as error:
            reason = str(error).strip().splitlines()[0] if str(error).strip() else repr(error)
            if 'timeout' in reason.lower() or not self._future.isFinished():
                raise NaoqiError(f'{self.what} failed: no answer within {self._timeout_s:g} s') from None
            if self._session.isConnected():
                raise NaoqiRemoteError(f'{self.what} failed: {reason}') from None
            raise NaoqiError(f'{self.what} failed: {reason}') from None
        if self.answered_at is None:
            self.answered_at = self._clock()
        return value


class NaoRobot:
    """The robot's NAOqi services behind one session, every call bounded by a timeout."""

    def __init__(self, session, settings: ConnectionSettings, clock=time.monotonic):
        self._session = session
        self._settings = settings
        self._clock = clock
        self._services = {}

    def has_service(self, name: str) -> bool:
        try:
            self._service(name)
        except NaoqiError:
            return False
        return True

    def _service(self, name: str):
        if name not in self._services:
            try:
                timeout_ms = round(self._settings.call_timeout_s * 1000)
                self._services[name] = self._session.service(name, _async=True).value(timeout_ms)
            except RuntimeError as error:
                raise NaoqiError(f'{name} unavailable at {self._settings.url}: {str(error).strip()}') from None
        return self._services[name]

    def start(self, service: str, method: str, *args, motion: bool = False, on_done=None) -> Call:
        """service.method(*args) sent now, answered later (Call); motion=True: it may take motion_timeout_s."""
        proxy = self._service(service)
        timeout_s = self._settings.motion_timeout_s if motion else self._settings.call_timeout_s
        try:
            future = getattr(proxy, method)(*args, _async=True)
        except RuntimeError as error:
            raise NaoqiError(f'{service}.{method} failed: {str(error).strip()}') from None
        return Call(future, f'{service}.{method}', timeout_s, self._session, self._clock, on_done)

    def _call(self, service: str, method: str, *args, motion: bool = False):
        """service.method(*args), waited for; motion=True for calls that block until the robot has moved."""
        return self.start(service, method, *args, motion=motion).result()

    # ALMotion / ALRobotPosture
    def wake_up(self) -> None:
        self._call('ALMotion', 'wakeUp', motion=True)

    def go_to_posture(self, posture: str, speed: float) -> None:
        if not self._call('ALRobotPosture', 'goToPosture', posture, float(speed), motion=True):
            raise NaoqiError(f'ALRobotPosture.goToPosture({posture!r}) did not reach the posture')

    def move_init(self) -> None:
        self._call('ALMotion', 'moveInit', motion=True)

    def center_head(self, speed: float = 0.2) -> None:
        """Head yaw and pitch to zero: the laser head then scans level, straight ahead of base_link."""
        self._call('ALMotion', 'setAngles', ['HeadYaw', 'HeadPitch'], [0.0, 0.0], float(speed))

    def start_move(self, vx: float, vy: float, wz: float, move_config: list | None = None, on_done=None) -> Call:
        """Walk at a body-frame velocity (m/s, rad/s) until told otherwise: ALMotion.move has no timeout."""
        args = (float(vx), float(vy), float(wz)) + ((move_config,) if move_config else ())
        return self.start('ALMotion', 'move', *args, on_done=on_done)

    def start_stop_move(self, on_done=None) -> Call:
        """stopMove blocks on the robot until the walk has finished its steps (about a second)."""
        return self.start('ALMotion', 'stopMove', motion=True, on_done=on_done)

    def stop_move(self) -> None:
        self.start_stop_move().result()

    def is_awake(self) -> bool:
        """ALMotion.robotIsWakeUp: false once rested (chest button, rest(), the fall manager after a fall)."""
        return bool(self.start_is_awake().result())

    def step_maxima(self) -> dict:
        return step_maxima(self._call('ALMotion', 'getMoveConfig', 'Max'))

    def rest(self) -> None:
        self._call('ALMotion', 'rest', motion=True)

    def torso_pose(self, use_sensors: bool) -> list:
        """[x, y, z, wx, wy, wz] of the torso in FRAME_WORLD: base_link and the laser ride on it.

        getRobotPosition would be the feet's average, which moves a step at a
        time; naoqi_driver's odometry uses this call too.
        """
        return list(self.start_torso_pose(use_sensors).result())

    def start_torso_pose(self, use_sensors: bool, on_done=None) -> Call:
        return self.start('ALMotion', 'getPosition', 'Torso', FRAME_WORLD, bool(use_sensors), on_done=on_done)

    def body_names(self) -> list:
        return list(self._call('ALMotion', 'getBodyNames', 'Body'))

    def start_body_angles(self, on_done=None) -> Call:
        """Measured joint angles (rad) in the order of body_names()."""
        return self.start('ALMotion', 'getAngles', 'Body', True, on_done=on_done)

    def start_is_awake(self, on_done=None) -> Call:
        return self.start('ALMotion', 'robotIsWakeUp', on_done=on_done)

    def start_insert(self, key: str, value, on_done=None) -> Call:
        """ALMemory.insertData: how the bridge's heartbeat reaches a watchdog running on the robot."""
        return self.start('ALMemory', 'insertData', key, value, on_done=on_done)

    # ALMemory, the laser head and the sonars
    def memory_value(self, key: str):
        return self._call('ALMemory', 'getData', key)

    def memory_values(self, keys) -> list:
        return list(self.start_memory_values(keys).result())

    def start_memory_values(self, keys, on_done=None) -> Call:
        return self.start('ALMemory', 'getListData', list(keys), on_done=on_done)

    def configure_laser(self, min_angle: float, max_angle: float, min_range_mm: int, max_range_mm: int) -> None:
        self._call('ALLaser', 'setOpeningAngle', float(min_angle), float(max_angle))
        self._call('ALLaser', 'setDetectingLength', int(min_range_mm), int(max_range_mm))
        self._call('ALLaser', 'laserON')

    def laser_off(self) -> None:
        self._call('ALLaser', 'laserOFF')

    def subscribe_sonar(self, subscriber: str) -> None:
        """ALSonar only runs with a subscriber (NAOqi < 2.9; 2.9 has no ALSonar and always updates the keys)."""
        if self.has_service('ALSonar'):
            self._call('ALSonar', 'subscribe', subscriber)

    def unsubscribe_sonar(self, subscriber: str) -> None:
        if self.has_service('ALSonar'):
            self._call('ALSonar', 'unsubscribe', subscriber)

    def close(self) -> None:
        """End the session; a session whose peer is already gone closes without complaint."""
        self._services.clear()
        try:
            self._session.close()
        except RuntimeError:
            pass
