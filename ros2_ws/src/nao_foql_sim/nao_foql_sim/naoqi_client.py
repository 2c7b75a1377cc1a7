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
getRobotPosition(useSensors) -> [x, y, theta] in FRAME_WORLD,
getRobotVelocity() -> [vx, vy, wz], getBodyNames("Body"),
getAngles("Body", useSensors); ALRobotPosture.goToPosture(name, speed) -> bool;
ALMemory.getData(key), getListData(keys); ALLaser.laserON(), laserOFF(),
setOpeningAngle(min_rad, max_rad), setDetectingLength(min_mm, max_mm);
ALSonar.subscribe(name), unsubscribe(name).
"""
from dataclasses import dataclass
from math import isfinite

import qi

from nao_foql_sim.walker import MAX_STEP_FORWARD_M, MAX_STEP_TURN_RAD

DEFAULT_PORT = 9559
"""NAOqi's plain-TCP port; NAOqi 2.9 takes authenticated connections on tcps port 9503."""

MAX_STEP_Y_M = 0.16
"""ALMotion's MaxStepY maximum (foot separation 0.10 m plus the sideways step, walker.py)."""

SONAR_KEYS = ('Device/SubDeviceList/US/Left/Sensor/Value', 'Device/SubDeviceList/US/Right/Sensor/Value')
"""NAO's sonar ranges in metres (naoqi_driver src/converters/sonar.cpp)."""

LASER_VALUE_KEY = 'Device/Laser/Value'
LASER_MIN_ANGLE_KEY = 'Device/Laser/MinAngle'
LASER_MAX_ANGLE_KEY = 'Device/Laser/MaxAngle'

_quiet = False


class NaoqiError(RuntimeError):
    """A NAOqi call failed or did not answer in time: the link is considered lost."""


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


def max_step_move_config() -> list:
    """ALMotion move config with the largest steps NAOqi's gait protection allows.

    With NAOqi's default gait (MaxStepX 0.04 m) NAO walks about 0.1 m/s; the
    limits the controller and the simulator use (0.16 m/s forward, walker.py)
    need these maxima.
    """
    return [['MaxStepX', MAX_STEP_FORWARD_M], ['MaxStepY', MAX_STEP_Y_M], ['MaxStepTheta', MAX_STEP_TURN_RAD]]


class NaoRobot:
    """The robot's NAOqi services behind one session, every call bounded by a timeout."""

    def __init__(self, session, settings: ConnectionSettings):
        self._session = session
        self._settings = settings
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
                self._services[name] = self._session.service(name, _async=True).value(self._timeout_ms(False))
            except RuntimeError as error:
                raise NaoqiError(f'{name} unavailable at {self._settings.url}: {str(error).strip()}') from None
        return self._services[name]

    def _timeout_ms(self, motion: bool) -> int:
        seconds = self._settings.motion_timeout_s if motion else self._settings.call_timeout_s
        return round(seconds * 1000)

    def _call(self, service: str, method: str, *args, motion: bool = False):
        """service.method(*args); motion=True for calls that block until the robot has moved."""
        proxy = self._service(service)
        try:
            return getattr(proxy, method)(*args, _async=True).value(self._timeout_ms(motion))
        except RuntimeError as error:
            reason = str(error).strip().splitlines()[0]
            if 'timeout' in reason.lower():
                limit = self._settings.motion_timeout_s if motion else self._settings.call_timeout_s
                reason = f'no answer within {limit:g} s'
            raise NaoqiError(f'{service}.{method} failed: {reason}') from None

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

    def move(self, vx: float, vy: float, wz: float, move_config: list | None = None) -> None:
        """Walk at a body-frame velocity (m/s, rad/s) until told otherwise: ALMotion.move has no timeout."""
        args = (float(vx), float(vy), float(wz)) + ((move_config,) if move_config else ())
        self._call('ALMotion', 'move', *args)

    def stop_move(self) -> None:
        self._call('ALMotion', 'stopMove', motion=True)

    def rest(self) -> None:
        self._call('ALMotion', 'rest', motion=True)

    def robot_position(self, use_sensors: bool) -> list:
        """[x, y, theta] of the robot on the ground in NAOqi's FRAME_WORLD (its dead reckoning since boot)."""
        return list(self._call('ALMotion', 'getRobotPosition', bool(use_sensors)))

    def robot_velocity(self) -> list:
        """[vx, vy, wz]; naoqi_driver publishes it as the base_link twist, and so does the bridge."""
        return list(self._call('ALMotion', 'getRobotVelocity'))

    def body_names(self) -> list:
        return list(self._call('ALMotion', 'getBodyNames', 'Body'))

    def body_angles(self, use_sensors: bool = True) -> list:
        """Joint angles (rad) in the order of body_names()."""
        return list(self._call('ALMotion', 'getAngles', 'Body', bool(use_sensors)))

    def head_angles(self) -> list:
        """Measured [HeadYaw, HeadPitch] (rad): the laser head turns with them."""
        return list(self._call('ALMotion', 'getAngles', ['HeadYaw', 'HeadPitch'], True))

    # ALMemory, the laser head and the sonars
    def memory_value(self, key: str):
        return self._call('ALMemory', 'getData', key)

    def memory_values(self, keys) -> list:
        return list(self._call('ALMemory', 'getListData', list(keys)))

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
