"""A fake NAOqi for testing the bridge over the real libqi protocol.

A local libqi session on loopback serves Python objects under NAOqi's service
names with NAOqi's method names and signatures (see nao_foql_sim/naoqi_client.py
for the sources): ALMotion, ALRobotPosture, ALMemory, ALLaser and ALSonar,
backed by a tiny kinematic robot standing in a scenario room:

- the base walks the last move() velocity exactly (clamped to NAO's limits,
  walker.WalkLimits), integrated in wall-clock time whenever it is asked;
- getRobotPosition reports the pose in a FRAME_WORLD that differs from the
  room frame by a fixed offset, as a real NAO's dead reckoning since boot does;
- getBodyNames("Body") lists the joints in NAOqi's chain order (Head, LArm,
  LLeg, RLeg, RArm), not the simulator's, and the angles follow the simulator's
  gait animation, so a bridge that does not map joints by name is caught;
- "Device/Laser/Value" is the ALLaser array (769 rows [length_mm, angle_rad,
  x_mm, y_mm], returns packed first, zero padding) from an analytic 2-D ray
  cast of the scenario at URG-04LX steps (2*pi/1024) from the head, which
  turns with HeadYaw; the sonars are the nearest return in a 30 deg cone
  20 deg either side of ahead (the fake's assumption), clipped to 0.25-2.55 m.

A test-only service, FakeNaoControl, tells the tests what the robot was asked
to do (calls(), with time.monotonic() stamps comparable across processes),
where it truly is (truePose(), room frame) and lets them turn the head.

Run as a process (so that killing it is a lost link): start_fake_naoqi(...),
or `python fake_naoqi.py --scenario NAME --url-file PATH [--port N]`.
"""
import argparse
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import qi

from nao_foql_sim.gait import GaitAnimator
from nao_foql_sim.robot_model import JOINT_INDEX, base_to_laser
from nao_foql_sim.scenario import load_scenario
from nao_foql_sim.walker import WalkLimits, body_increment, rotate, wrap_angle

NAOQI_BODY_ORDER = (
    'HeadYaw', 'HeadPitch',
    'LShoulderPitch', 'LShoulderRoll', 'LElbowYaw', 'LElbowRoll', 'LWristYaw', 'LHand',
    'LHipYawPitch', 'LHipRoll', 'LHipPitch', 'LKneePitch', 'LAnklePitch', 'LAnkleRoll',
    'RHipYawPitch', 'RHipRoll', 'RHipPitch', 'RKneePitch', 'RAnklePitch', 'RAnkleRoll',
    'RShoulderPitch', 'RShoulderRoll', 'RElbowYaw', 'RElbowRoll', 'RWristYaw', 'RHand',
)
CHAINS = {'Head': ('HeadYaw', 'HeadPitch')}
POSTURES = ('Stand', 'StandInit', 'StandZero', 'Crouch', 'Sit', 'SitRelax', 'LyingBelly', 'LyingBack')
DEFAULT_WORLD_OFFSET = (1.3, -0.4, 0.7)

URG_MIDDLE_INDEX, URG_RESOLUTION, URG_FIRST_INDEX, URG_LAST_INDEX = 384, 1024, 44, 725
URG_DATA_MAX = 769
LASER_LENGTH_LIMITS_MM = (20, 5600)

SONAR_AXIS_RAD, SONAR_HALF_CONE_RAD, SONAR_RANGE_M = 0.35, 0.26, (0.25, 2.55)
SONAR_KEYS = {'Device/SubDeviceList/US/Left/Sensor/Value': 1.0, 'Device/SubDeviceList/US/Right/Sensor/Value': -1.0}


def _plain(value):
    """Arguments as plain Python (qi hands over lists and floats; keep the log printable and comparable)."""
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value


class FakeNao:
    """The robot behind the fake services; every method takes the lock and first brings the motion up to now."""

    def __init__(self, scenario, world_offset=DEFAULT_WORLD_OFFSET, laser_head=True, clock=time.monotonic):
        self.scenario = scenario
        self.laser_head = laser_head
        self._clock = clock
        self._lock = threading.RLock()
        self._world_offset = np.array(world_offset, dtype=float)
        self._pose = np.array([scenario.start.x, scenario.start.y, scenario.start.yaw])
        self._velocity = np.zeros(3)
        self._limits = WalkLimits()
        self._gait = GaitAnimator()
        self._head = {'HeadYaw': 0.0, 'HeadPitch': 0.0}
        self._updated = clock()
        self._awake = False
        self._posture = 'Crouch'
        self._laser_on = False
        self._laser_indices = (URG_FIRST_INDEX, URG_LAST_INDEX)
        self._laser_lengths = LASER_LENGTH_LIMITS_MM
        self._sonar_subscribers = set()
        self._laser_origin = base_to_laser()[:2]
        self.calls = []

    def record(self, name, *args):
        with self._lock:
            self._advance()
            self.calls.append([self._clock(), name, *(_plain(arg) for arg in args)])

    def _advance(self):
        now = self._clock()
        dt = now - self._updated
        self._updated = now
        if dt <= 0.0:
            return
        increment = body_increment(self._velocity, dt)
        self._pose[:2] += rotate(increment[:2], self._pose[2])
        self._pose[2] = wrap_angle(self._pose[2] + increment[2])
        self._gait.advance(dt, *self._velocity)

    # ALMotion / ALRobotPosture
    def wake_up(self):
        with self._lock:
            self._awake, self._posture = True, 'Stand'

    def rest(self):
        with self._lock:
            self._advance()
            self._velocity[:] = 0.0
            self._awake, self._posture = False, 'Crouch'

    def go_to_posture(self, name):
        with self._lock:
            if name not in POSTURES:
                return False
            self._advance()
            self._velocity[:] = 0.0
            self._awake, self._posture = True, name
            return True

    def move(self, vx, vy, wz):
        with self._lock:
            self._advance()
            if self._awake:
                self._velocity = self._limits.clamp(vx, vy, wz)

    def stop_move(self):
        with self._lock:
            self._advance()
            self._velocity[:] = 0.0

    def robot_position(self):
        with self._lock:
            self._advance()
            ox, oy, oyaw = self._world_offset
            x, y = rotate(self._pose[:2], oyaw)
            return [float(ox + x), float(oy + y), float(wrap_angle(oyaw + self._pose[2]))]

    def robot_velocity(self):
        with self._lock:
            self._advance()
            return [float(value) for value in self._velocity]

    def angles(self, names):
        with self._lock:
            self._advance()
            if isinstance(names, str):
                names = NAOQI_BODY_ORDER if names == 'Body' else CHAINS.get(names, (names,))
            gait = self._gait.joint_positions()
            unknown = [name for name in names if name not in JOINT_INDEX]
            if unknown:
                raise RuntimeError(f'ALMotion.getAngles: unknown joint or chain {unknown[0]!r}')
            return [float(self._head.get(name, gait[JOINT_INDEX[name]])) for name in names]

    def set_angles(self, names, angles):
        with self._lock:
            names = [names] if isinstance(names, str) else list(names)
            angles = [angles] * len(names) if isinstance(angles, (int, float)) else list(angles)
            for name, angle in zip(names, angles):
                if name in self._head:
                    self._head[name] = float(angle)

    # ALLaser
    def set_laser(self, on=None, opening=None, lengths=None):
        with self._lock:
            if on is not None:
                self._laser_on = on
            if opening is not None:
                low, high = (URG_MIDDLE_INDEX + int(URG_RESOLUTION * angle / (2.0 * math.pi)) for angle in opening)
                low, high = max(low, URG_FIRST_INDEX), min(high, URG_LAST_INDEX)
                self._laser_indices = (low, high) if low < high else (URG_FIRST_INDEX, URG_LAST_INDEX)
            if lengths is not None:
                low, high = max(lengths[0], LASER_LENGTH_LIMITS_MM[0]), min(lengths[1], LASER_LENGTH_LIMITS_MM[1])
                self._laser_lengths = (low, high) if low < high else LASER_LENGTH_LIMITS_MM

    def laser_opening(self):
        with self._lock:
            return [float(2.0 * math.pi * (index - URG_MIDDLE_INDEX) / URG_RESOLUTION) for index in self._laser_indices]

    def _ray_ranges(self, head_angles):
        """Ranges (m) along head-frame angles from the laser, +inf where nothing is within 5.6 m."""
        x, y, yaw = self._pose
        origin = np.array([x, y]) + rotate(self._laser_origin, yaw)
        return self.scenario.ray_ranges(origin, yaw + self._head['HeadYaw'] + head_angles,
                                        LASER_LENGTH_LIMITS_MM[1] / 1000.0)

    def laser_value(self):
        with self._lock:
            self._advance()
            rows = []
            if self._laser_on:
                first, last = self._laser_indices
                angles = 2.0 * math.pi * (np.arange(first, last + 1) - URG_MIDDLE_INDEX) / URG_RESOLUTION
                low, high = self._laser_lengths
                for angle, distance in zip(angles, self._ray_ranges(angles)):
                    length = round(distance * 1000.0) if math.isfinite(distance) else 0
                    if low <= length <= high:
                        x, y = int(length * math.cos(angle)), int(length * math.sin(angle))
                        rows.append([length, float(angle), x, y])
            return rows + [[0, 0.0, 0, 0]] * (URG_DATA_MAX - len(rows))

    # ALSonar
    def subscribe_sonar(self, name, subscribe):
        with self._lock:
            (self._sonar_subscribers.add if subscribe else self._sonar_subscribers.discard)(name)

    def sonar_value(self, side):
        with self._lock:
            self._advance()
            if not self._sonar_subscribers:
                return 0.0
            cone = side * SONAR_AXIS_RAD + np.linspace(-SONAR_HALF_CONE_RAD, SONAR_HALF_CONE_RAD, 7)
            nearest = float(np.min(self._ray_ranges(cone - self._head['HeadYaw'])))
            return float(np.clip(nearest, *SONAR_RANGE_M)) if math.isfinite(nearest) else SONAR_RANGE_M[1]

    def memory(self, key):
        if key == 'Device/Laser/Value' and self.laser_head:
            return self.laser_value()
        if key in ('Device/Laser/MinAngle', 'Device/Laser/MaxAngle') and self.laser_head:
            return self.laser_opening()[key.endswith('MaxAngle')]
        if key in SONAR_KEYS:
            return self.sonar_value(SONAR_KEYS[key])
        raise RuntimeError(f'ALMemory::getData: data not found: {key}')

    def call_log(self):
        with self._lock:
            return [list(call) for call in self.calls]

    def state(self):
        with self._lock:
            self._advance()
            return {'awake': self._awake, 'posture': self._posture, 'laser_on': self._laser_on,
                    'sonar_subscribers': sorted(self._sonar_subscribers),
                    'velocity': [float(v) for v in self._velocity], 'head': dict(self._head)}

    def true_pose(self):
        with self._lock:
            self._advance()
            return [float(value) for value in self._pose]


class ALMotion:
    def __init__(self, nao):
        self._nao = nao

    @qi.bind(qi.Bool, ())
    def wakeUp(self):
        self._nao.record('ALMotion.wakeUp')
        self._nao.wake_up()
        return True

    @qi.bind(qi.Void, ())
    def rest(self):
        self._nao.record('ALMotion.rest')
        self._nao.rest()

    @qi.bind(qi.Bool, ())
    def robotIsWakeUp(self):
        return self._nao.state()['awake']

    @qi.bind(qi.Void, ())
    def moveInit(self):
        self._nao.record('ALMotion.moveInit')

    @qi.bind(qi.Void, (qi.Float, qi.Float, qi.Float), methodName='move')
    def move_velocity(self, x, y, theta):
        self._nao.record('ALMotion.move', x, y, theta)
        self._nao.move(x, y, theta)

    @qi.bind(qi.Void, (qi.Float, qi.Float, qi.Float, qi.Dynamic), methodName='move')
    def move_velocity_with_config(self, x, y, theta, move_config):
        self._nao.record('ALMotion.move', x, y, theta, move_config)
        self._nao.move(x, y, theta)

    @qi.bind(qi.Bool, ())
    def stopMove(self):
        self._nao.record('ALMotion.stopMove')
        self._nao.stop_move()
        return True

    @qi.bind(qi.Void, (qi.Dynamic, qi.Dynamic, qi.Float))
    def setAngles(self, names, angles, fraction_max_speed):
        self._nao.record('ALMotion.setAngles', names, angles, fraction_max_speed)
        self._nao.set_angles(names, angles)

    @qi.bind(qi.List(qi.Float), (qi.Bool,))
    def getRobotPosition(self, use_sensors):
        return self._nao.robot_position()

    @qi.bind(qi.List(qi.Float), ())
    def getRobotVelocity(self):
        return self._nao.robot_velocity()

    @qi.bind(qi.List(qi.String), (qi.String,))
    def getBodyNames(self, name):
        if name != 'Body':
            raise RuntimeError(f'ALMotion.getBodyNames: the fake knows only "Body", got {name!r}')
        return list(NAOQI_BODY_ORDER)

    @qi.bind(qi.List(qi.Float), (qi.Dynamic, qi.Bool))
    def getAngles(self, names, use_sensors):
        return self._nao.angles(names)


class ALRobotPosture:
    def __init__(self, nao):
        self._nao = nao

    @qi.bind(qi.Bool, (qi.String, qi.Float))
    def goToPosture(self, posture_name, max_speed_fraction):
        self._nao.record('ALRobotPosture.goToPosture', posture_name, max_speed_fraction)
        return self._nao.go_to_posture(posture_name)


class ALMemory:
    def __init__(self, nao):
        self._nao = nao

    @qi.bind(qi.Dynamic, (qi.String,))
    def getData(self, key):
        return self._nao.memory(key)

    @qi.bind(qi.Dynamic, (qi.Dynamic,))
    def getListData(self, keys):
        return [self._nao.memory(key) for key in keys]


class ALLaser:
    def __init__(self, nao):
        self._nao = nao

    @qi.bind(qi.Void, ())
    def laserON(self):
        self._nao.record('ALLaser.laserON')
        self._nao.set_laser(on=True)

    @qi.bind(qi.Void, ())
    def laserOFF(self):
        self._nao.record('ALLaser.laserOFF')
        self._nao.set_laser(on=False)

    @qi.bind(qi.Void, (qi.Float, qi.Float))
    def setOpeningAngle(self, angle_min, angle_max):
        self._nao.record('ALLaser.setOpeningAngle', angle_min, angle_max)
        self._nao.set_laser(opening=(angle_min, angle_max))

    @qi.bind(qi.Void, (qi.Int32, qi.Int32))
    def setDetectingLength(self, length_min, length_max):
        self._nao.record('ALLaser.setDetectingLength', length_min, length_max)
        self._nao.set_laser(lengths=(length_min, length_max))


class ALSonar:
    def __init__(self, nao):
        self._nao = nao

    @qi.bind(qi.Void, (qi.String,))
    def subscribe(self, name):
        self._nao.record('ALSonar.subscribe', name)
        self._nao.subscribe_sonar(name, True)

    @qi.bind(qi.Void, (qi.String,))
    def unsubscribe(self, name):
        self._nao.record('ALSonar.unsubscribe', name)
        self._nao.subscribe_sonar(name, False)


class FakeNaoControl:
    """Test-only: what the robot was asked, where it truly is, and a hand on its head."""

    def __init__(self, nao):
        self._nao = nao

    @qi.bind(qi.Dynamic, ())
    def calls(self):
        return self._nao.call_log()

    @qi.bind(qi.List(qi.Double), ())
    def truePose(self):
        return self._nao.true_pose()

    @qi.bind(qi.Dynamic, ())
    def state(self):
        return self._nao.state()

    @qi.bind(qi.Void, (qi.Double, qi.Double))
    def setHeadAngles(self, yaw, pitch):
        self._nao.set_angles(['HeadYaw', 'HeadPitch'], [yaw, pitch])


def serve(nao: FakeNao, port: int = 0):
    """Register the fake services on a loopback session; return (session, url)."""
    qi.logging.setLevel(qi.logging.ERROR)
    session = qi.Session()
    session.listenStandalone([f'tcp://127.0.0.1:{port}'])
    services = [ALMotion(nao), ALRobotPosture(nao), ALMemory(nao), FakeNaoControl(nao)]
    names = ['ALMotion', 'ALRobotPosture', 'ALMemory', 'FakeNaoControl']
    if nao.laser_head:
        services.append(ALLaser(nao))
        names.append('ALLaser')
    services.append(ALSonar(nao))
    names.append('ALSonar')
    for name, service in zip(names, services):
        session.registerService(name, service)
    url = next(endpoint for endpoint in session.endpoints() if endpoint.startswith('tcp://127.0.0.1:'))
    return session, url


class InProcessFakeNaoqi:
    """A fake NAOqi served by this process (fast, for tests without ROS); drop() is a lost link."""

    def __init__(self, scenario='paper_two_obstacles', laser_head=True, port=0):
        self._scenario = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
        self._laser_head = laser_head
        self.nao = FakeNao(self._scenario, laser_head=laser_head)
        self._session, self.url = serve(self.nao, port)
        self.port = int(self.url.rsplit(':', 1)[1])

    def drop(self):
        """Close the serving session: every client's calls fail from now on."""
        self._session.close()

    def restart(self):
        """A freshly booted robot on the same port (a new FakeNao, same world offset)."""
        self.nao = FakeNao(self._scenario, laser_head=self._laser_head)
        self._session, _ = serve(self.nao, self.port)


class FakeNaoqiProcess:
    """A fake NAOqi in its own process group (kill() is a lost link); url and port once it serves."""

    def __init__(self, work_dir, scenario='paper_two_obstacles', port=0, laser_head=True, timeout=20.0):
        work_dir = Path(work_dir)
        work_dir.mkdir(parents=True, exist_ok=True)
        url_file = work_dir / f'fake_naoqi_{os.getpid()}_{time.monotonic_ns()}.url'
        argv = [sys.executable, str(Path(__file__).resolve()), '--scenario', str(scenario),
                '--port', str(port), '--url-file', str(url_file)] + ([] if laser_head else ['--no-laser-head'])
        self.log_path = url_file.with_suffix('.log')
        self._log = open(self.log_path, 'wb')
        self.popen = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, start_new_session=True)
        deadline = time.monotonic() + timeout
        while not url_file.is_file():
            if self.popen.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f'fake NAOqi did not start: {self.log_path.read_text(errors="replace")}')
            time.sleep(0.02)
        self.url = url_file.read_text().strip()
        self.port = int(self.url.rsplit(':', 1)[1])
        self._control_session = None

    def control(self):
        """The FakeNaoControl service, over a session of this (test) process."""
        if self._control_session is None:
            qi.logging.setLevel(qi.logging.ERROR)
            self._control_session = qi.Session()
            self._control_session.connect(self.url)
        return self._control_session.service('FakeNaoControl')

    def calls(self, method=None):
        """The fake's call log ([time, 'Service.method', args...]), all of it or one method's."""
        return [call for call in self.control().calls() if method is None or call[1] == method]

    def _close_control(self):
        if self._control_session is not None:
            self._control_session.close()
            self._control_session = None

    def kill(self):
        """SIGKILL: the robot vanishes from the network without a word."""
        self._close_control()
        self._signal(signal.SIGKILL)
        self.popen.wait(timeout=10)
        self._log.close()

    def stop(self):
        self._close_control()
        if self.popen.poll() is None:
            self._signal(signal.SIGTERM)
            try:
                self.popen.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._signal(signal.SIGKILL)
                self.popen.wait(timeout=10)
        self._log.close()

    def _signal(self, sig):
        try:
            os.killpg(self.popen.pid, sig)
        except ProcessLookupError:
            pass


def start_fake_naoqi(work_dir, scenario='paper_two_obstacles', port=0, laser_head=True) -> FakeNaoqiProcess:
    """Start a fake NAOqi serving `scenario` on tcp://127.0.0.1:port (0: a free port); see .port and .url."""
    return FakeNaoqiProcess(work_dir, scenario, port, laser_head)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scenario', default='paper_two_obstacles', help='shipped scenario name or YAML path')
    parser.add_argument('--port', type=int, default=0, help='loopback port (0: any free port)')
    parser.add_argument('--url-file', type=Path, required=True, help='written with the URL once serving')
    parser.add_argument('--no-laser-head', action='store_true', help='a NAO without the laser head (no ALLaser)')
    args = parser.parse_args(argv)
    stop_signals = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, stop_signals)  # before libqi starts its threads, so sigwait gets them
    nao = FakeNao(load_scenario(args.scenario), laser_head=not args.no_laser_head)
    session, url = serve(nao, args.port)
    partial = args.url_file.with_suffix('.partial')
    partial.write_text(url)
    partial.replace(args.url_file)
    print(f'fake NAOqi serving {url}', flush=True)
    signal.sigwait(stop_signals)
    session.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
