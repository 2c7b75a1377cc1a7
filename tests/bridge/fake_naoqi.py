"""A fake NAOqi for testing the bridge over the real libqi protocol.

A local libqi session on loopback serves Python objects under NAOqi's service
names with NAOqi's method names and signatures (see nao_foql_sim/naoqi_client.py
for the sources): ALMotion, ALRobotPosture, ALMemory, ALLaser and ALSonar,
backed by a tiny kinematic robot standing in a scenario room:

- the base walks the last move() velocity exactly (clamped to NAO's limits,
  walker.WalkLimits), integrated in wall-clock time whenever it is asked;
- getPosition("Torso", FRAME_WORLD, ...) reports that pose in a FRAME_WORLD
  that differs from the room frame by a fixed offset, as a real NAO's dead
  reckoning since boot does; getRobotPosition is the feet's pose, which (as the
  average of the two feet) moves only when a foot lands, once per
  STEP_PERIOD_S, so it lags the torso by up to a step while walking;
- getRobotVelocity is a FRAME_WORLD velocity, as NAOqi documents it ("World
  Absolute Robot Velocity");
- getBodyNames("Body") lists the joints in NAOqi's chain order (Head, LArm,
  LLeg, RLeg, RArm), not the simulator's, and the angles follow the simulator's
  gait animation, so a bridge that does not map joints by name is caught;
- the room has walls 1 m beyond the course (in_a_room);
- "Device/Laser/Value" is the ALLaser array (769 rows [length_mm, angle_rad,
  x_mm, y_mm], returns packed first, zero padding) from an analytic 2-D ray
  cast of the scenario at URG-04LX steps (2*pi/1024) from the head, which
  turns with HeadYaw; the sonars are the nearest return in a 30 deg cone
  20 deg either side of ahead (the fake's assumption), clipped to 0.25-2.55 m.

A test-only service, FakeNaoControl, tells the tests what the robot was asked
to do (calls(), with time.monotonic() stamps comparable across processes),
where it truly is (truePose(), room frame) and lets them turn the head.

It also misbehaves like a real robot when told to (FakeNao attributes, or
FakeNaoControl in another process):
- laser_fault 'no_value_key': ALLaser runs but never reached the URG, so
  ALMemory has no Device/Laser/* keys (ALLaser's thread exits before
  inserting them); 'no_returns': the keys exist but every row is padding;
- error_sector (low, high), head-frame radians: the URG returns error codes
  there (dark or glossy surface), and ALLaser drops those rows;
- rest() (the chest button, or the fall manager after a fall): motors off,
  robotIsWakeUp() false, move() ignored;
- stop_move_delay_s: stopMove blocks that long, as it does while the walk
  finishes its steps;
- sonars read 0.0 until someone subscribes to ALSonar;
- LatencyRelay: a TCP relay in front of it adding a round-trip time, as Wi-Fi
  does (this kernel has no netem); InProcessFakeNaoqi(round_trip_s=...) puts
  one in front; drop()/restore() lose and give back the connection to the
  same robot, restart() boots a new one.

Run as a process (so that killing it is a lost link): start_fake_naoqi(...),
or `python fake_naoqi.py --scenario NAME --url-file PATH [--port N]`.
"""
import argparse
import asyncio
import dataclasses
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

from nao_foql_sim.gait import STEP_PERIOD_S, GaitAnimator
from nao_foql_sim.robot_model import JOINT_INDEX, base_to_laser
from nao_foql_sim.scenario import Obstacle, load_scenario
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
JOINT_SENSOR_KEY = 'Device/SubDeviceList/{}/Position/Sensor/Value'
LASER_KEYS = ('Device/Laser/Value', 'Device/Laser/MinAngle', 'Device/Laser/MaxAngle')
LASER_ENABLE_KEY = 'Device/Laser/LaserEnable'
LASER_FAULTS = ('', 'no_value_key', 'no_returns')
FRAME_WORLD = 1
ROOM_MARGIN_M, WALL_THICKNESS_M = 1.0, 0.1
TORSO_HEIGHT_M = 0.33
MOVE_CONFIG_MAX = [['MaxStepX', 0.08], ['MaxStepY', 0.16], ['MaxStepTheta', 0.524], ['MaxStepFrequency', 1.0],
                   ['StepHeight', 0.04], ['TorsoWx', 0.122], ['TorsoWy', 0.122]]
"""ALMotion.getMoveConfig("Max") of a NAO (Aldebaran's documentation of the move config)."""


def _plain(value):
    """Arguments as plain Python (qi hands over lists and floats; keep the log printable and comparable)."""
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value


def in_a_room(scenario):
    """The scenario inside the four walls of a room 1 m beyond its start, goal and obstacles.

    A real laboratory has walls within the laser head's 5.6 m; without them
    nearly every beam would get no row (NaN, unknown) and the safety stop would
    rightly call the scan blind.
    """
    xs = [scenario.start.x, scenario.goal[0]] + [o.x for o in scenario.obstacles]
    ys = [scenario.start.y, scenario.goal[1]] + [o.y for o in scenario.obstacles]
    low_x, high_x = min(xs) - ROOM_MARGIN_M, max(xs) + ROOM_MARGIN_M
    low_y, high_y = min(ys) - ROOM_MARGIN_M, max(ys) + ROOM_MARGIN_M
    width, depth = high_x - low_x, high_y - low_y

    def wall(x, y, sx, sy):
        return Obstacle('box', x, y, 2.0, False, size=(sx, sy, 2.0))

    walls = (wall(low_x, (low_y + high_y) / 2, WALL_THICKNESS_M, depth),
             wall(high_x, (low_y + high_y) / 2, WALL_THICKNESS_M, depth),
             wall((low_x + high_x) / 2, low_y, width, WALL_THICKNESS_M),
             wall((low_x + high_x) / 2, high_y, width, WALL_THICKNESS_M))
    return dataclasses.replace(scenario, obstacles=tuple(scenario.obstacles) + walls)


class FakeNao:
    """The robot behind the fake services; every method takes the lock and first brings the motion up to now."""

    def __init__(self, scenario, world_offset=DEFAULT_WORLD_OFFSET, laser_head=True, laser_fault='',
                 room=True, clock=time.monotonic):
        if laser_fault not in LASER_FAULTS:
            raise ValueError(f'laser_fault must be one of {LASER_FAULTS}, got {laser_fault!r}')
        self.scenario = scenario
        self._room = in_a_room(scenario) if room else scenario
        self.laser_head = laser_head
        self.laser_fault = laser_fault
        self.error_sector = None
        self.stop_move_delay_s = 0.0
        self.move_config_max = [list(item) for item in MOVE_CONFIG_MAX]
        self._inserted = {}
        self._clock = clock
        self._lock = threading.RLock()
        self._world_offset = np.array(world_offset, dtype=float)
        self._pose = np.array([scenario.start.x, scenario.start.y, scenario.start.yaw])
        self._feet_pose = self._pose.copy()
        self._since_footfall = 0.0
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
        if not np.any(self._velocity):
            self._feet_pose, self._since_footfall = self._pose.copy(), 0.0   # standing: feet under the torso
            return
        self._since_footfall += dt
        if self._since_footfall >= STEP_PERIOD_S:
            self._feet_pose, self._since_footfall = self._pose.copy(), self._since_footfall % STEP_PERIOD_S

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
            delay = self.stop_move_delay_s
        time.sleep(delay)   # the walk finishing its steps; other calls are served meanwhile

    def _in_world(self, pose):
        ox, oy, oyaw = self._world_offset
        x, y = rotate(pose[:2], oyaw)
        return [float(ox + x), float(oy + y), float(wrap_angle(oyaw + pose[2]))]

    def robot_position(self):
        """The feet's pose in FRAME_WORLD (getRobotPosition)."""
        with self._lock:
            self._advance()
            return self._in_world(self._feet_pose)

    def torso_position(self):
        """getPosition("Torso", FRAME_WORLD, ...): [x, y, z, wx, wy, wz]."""
        with self._lock:
            self._advance()
            x, y, yaw = self._in_world(self._pose)
            return [x, y, TORSO_HEIGHT_M, 0.0, 0.0, yaw]

    def robot_velocity(self):
        """getRobotVelocity: the velocity in FRAME_WORLD."""
        with self._lock:
            self._advance()
            vx, vy = rotate(self._velocity[:2], self._world_offset[2] + self._pose[2])
            return [float(vx), float(vy), float(self._velocity[2])]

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
        return self._room.ray_ranges(origin, yaw + self._head['HeadYaw'] + head_angles,
                                        LASER_LENGTH_LIMITS_MM[1] / 1000.0)

    def laser_value(self):
        with self._lock:
            self._advance()
            rows = []
            if self._laser_on:
                first, last = self._laser_indices
                angles = 2.0 * math.pi * (np.arange(first, last + 1) - URG_MIDDLE_INDEX) / URG_RESOLUTION
                low, high = self._laser_lengths
                if self.laser_fault == 'no_returns':
                    angles = angles[:0]
                for angle, distance in zip(angles, self._ray_ranges(angles)):
                    length = round(distance * 1000.0) if math.isfinite(distance) else 0
                    if self.error_sector is not None and self.error_sector[0] <= angle <= self.error_sector[1]:
                        length = 0   # an URG error code (< 20 mm): ALLaser drops the row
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
        laser_keys = self.laser_head and not self.laser_fault == 'no_value_key'
        if key == 'Device/Laser/Value' and laser_keys:
            return self.laser_value()
        if key in ('Device/Laser/MinAngle', 'Device/Laser/MaxAngle') and laser_keys:
            return self.laser_opening()[key.endswith('MaxAngle')]
        if key == LASER_ENABLE_KEY and self.laser_head:
            with self._lock:
                return self._laser_on
        if key in SONAR_KEYS:
            return self.sonar_value(SONAR_KEYS[key])
        if key.startswith('Device/SubDeviceList/') and key.endswith('/Position/Sensor/Value'):
            return self.angles([key.split('/')[2]])[0]
        with self._lock:
            if key in self._inserted:
                return self._inserted[key]
        raise RuntimeError(f'ALMemory::getData: data not found: {key}')

    def insert(self, key, value):
        with self._lock:
            self._inserted[key] = value

    def call_log(self):
        with self._lock:
            return [list(call) for call in self.calls]

    def state(self):
        with self._lock:
            self._advance()
            return {'awake': self._awake, 'posture': self._posture, 'laser_on': self._laser_on,
                    'sonar_subscribers': sorted(self._sonar_subscribers),
                    'velocity': [float(v) for v in self._velocity], 'head': dict(self._head),
                    'inserted': dict(self._inserted)}

    def true_pose(self):
        with self._lock:
            self._advance()
            return [float(value) for value in self._pose]


@qi.multiThreaded()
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

    @qi.bind(qi.List(qi.Float), (qi.String, qi.Int32, qi.Bool))
    def getPosition(self, name, frame, use_sensors):
        if name != 'Torso' or frame != FRAME_WORLD:
            raise RuntimeError(f'ALMotion.getPosition: the fake knows only "Torso" in FRAME_WORLD, '
                               f'got {name!r}, frame {frame}')
        return self._nao.torso_position()

    @qi.bind(qi.Dynamic, (qi.String,))
    def getMoveConfig(self, name):
        if name != 'Max':
            raise RuntimeError(f'ALMotion.getMoveConfig: the fake knows only "Max", got {name!r}')
        return self._nao.move_config_max

    @qi.bind(qi.Bool, ())
    def moveIsActive(self):
        return any(self._nao.state()['velocity'])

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


@qi.multiThreaded()
class ALMemory:
    def __init__(self, nao):
        self._nao = nao

    @qi.bind(qi.Void, (qi.String, qi.Dynamic))
    def insertData(self, key, value):
        self._nao.insert(key, value)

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

    @qi.bind(qi.Void, ())
    def rest(self):
        """The chest button (or the fall manager): the robot rests without the bridge asking."""
        self._nao.rest()

    @qi.bind(qi.Void, (qi.String,))
    def setLaserFault(self, fault):
        if fault not in LASER_FAULTS:
            raise RuntimeError(f'laser fault must be one of {LASER_FAULTS}, got {fault!r}')
        self._nao.laser_fault = fault

    @qi.bind(qi.Void, (qi.Double, qi.Double))
    def setErrorSector(self, low, high):
        self._nao.error_sector = (low, high) if low < high else None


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


class LatencyRelay:
    """A TCP relay to 127.0.0.1:target_port that delays every chunk by round_trip_s / 2 each way, in order.

    libqi reaches every service through the session's one connection, so a
    client that connects to the relay's port sees the robot round_trip_s away,
    and calls in flight together overlap as they would over Wi-Fi.
    """

    def __init__(self, target_port: int, round_trip_s: float):
        self.target_port, self.one_way_s = target_port, round_trip_s / 2.0
        self._loop = asyncio.new_event_loop()
        ready = threading.Event()
        self._thread = threading.Thread(target=self._serve, args=(ready,), name='latency_relay', daemon=True)
        self._thread.start()
        ready.wait()

    def _serve(self, ready):
        asyncio.set_event_loop(self._loop)
        self._server = self._loop.run_until_complete(asyncio.start_server(self._connection, '127.0.0.1', 0))
        self.port = self._server.sockets[0].getsockname()[1]
        ready.set()
        self._loop.run_forever()

    async def _pipe(self, reader, writer):
        queue = asyncio.Queue()

        async def deliver():
            while True:
                due, data = await queue.get()
                await asyncio.sleep(max(0.0, due - time.monotonic()))
                if not data:
                    writer.close()
                    return
                writer.write(data)
                await writer.drain()

        delivering = asyncio.ensure_future(deliver())
        try:
            while True:
                data = await reader.read(65536)
                await queue.put((time.monotonic() + self.one_way_s, data))
                if not data:
                    break
            await delivering
        except (ConnectionError, OSError, asyncio.CancelledError):
            delivering.cancel()
            writer.close()

    async def _connection(self, reader, writer):
        """One client's connection; cancelled by close(), which it takes as the end (asyncio would log it)."""
        try:
            upstream_reader, upstream_writer = await asyncio.open_connection('127.0.0.1', self.target_port)
            await asyncio.gather(self._pipe(reader, upstream_writer), self._pipe(upstream_reader, writer),
                                 return_exceptions=True)
        except (OSError, asyncio.CancelledError):
            writer.close()

    async def _shutdown(self):
        self._server.close()
        tasks = [task for task in asyncio.all_tasks() if task is not asyncio.current_task()]
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    def close(self):
        """Cut the link: every connection through the relay closes (idempotent)."""
        if self._loop.is_closed():
            return
        asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop).result(timeout=5)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=5)
        self._loop.close()


class InProcessFakeNaoqi:
    """A fake NAOqi served by this process (fast, for tests without ROS); drop() is a lost link.

    With round_trip_s > 0 the bridge is to connect to .port/.url, a
    LatencyRelay in front of the fake (.robot_port is the fake itself).
    """

    def __init__(self, scenario='paper_two_obstacles', laser_head=True, port=0, laser_fault='', round_trip_s=0.0):
        self._scenario = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
        self._laser_head = laser_head
        self.nao = FakeNao(self._scenario, laser_head=laser_head, laser_fault=laser_fault)
        self._session, robot_url = serve(self.nao, port)
        self.robot_port = int(robot_url.rsplit(':', 1)[1])
        self.relay = LatencyRelay(self.robot_port, round_trip_s) if round_trip_s > 0 else None
        self.port = self.relay.port if self.relay else self.robot_port
        self.url = f'tcp://127.0.0.1:{self.port}'

    def drop(self):
        """Close the serving session: every client's calls fail from now on (the relay, if any, stays)."""
        self._session.close()

    def restore(self):
        """The same robot reachable again on the same port (Wi-Fi back; nothing on the robot changed)."""
        self._session, _ = serve(self.nao, self.robot_port)

    def restart(self):
        """A freshly booted robot on the same port (a new FakeNao, same world offset)."""
        self.nao = FakeNao(self._scenario, laser_head=self._laser_head)
        self._session, _ = serve(self.nao, self.robot_port)

    def close(self):
        self.drop()
        if self.relay is not None:
            self.relay.close()


class FakeNaoqiProcess:
    """A fake NAOqi in its own process group (kill() is a lost link); url and port once it serves."""

    def __init__(self, work_dir, scenario='paper_two_obstacles', port=0, laser_head=True, laser_fault='',
                 timeout=20.0):
        work_dir = Path(work_dir)
        work_dir.mkdir(parents=True, exist_ok=True)
        url_file = work_dir / f'fake_naoqi_{os.getpid()}_{time.monotonic_ns()}.url'
        argv = [sys.executable, str(Path(__file__).resolve()), '--scenario', str(scenario),
                '--port', str(port), '--url-file', str(url_file), '--laser-fault', laser_fault]
        argv += [] if laser_head else ['--no-laser-head']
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


def start_fake_naoqi(work_dir, scenario='paper_two_obstacles', port=0, laser_head=True,
                     laser_fault='') -> FakeNaoqiProcess:
    """Start a fake NAOqi serving `scenario` on tcp://127.0.0.1:port (0: a free port); see .port and .url."""
    return FakeNaoqiProcess(work_dir, scenario, port, laser_head, laser_fault)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scenario', default='paper_two_obstacles', help='shipped scenario name or YAML path')
    parser.add_argument('--port', type=int, default=0, help='loopback port (0: any free port)')
    parser.add_argument('--url-file', type=Path, required=True, help='written with the URL once serving')
    parser.add_argument('--no-laser-head', action='store_true', help='a NAO without the laser head (no ALLaser)')
    parser.add_argument('--laser-fault', default='', choices=LASER_FAULTS, help='a laser head that misbehaves')
    args = parser.parse_args(argv)
    stop_signals = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, stop_signals)  # before libqi starts its threads, so sigwait gets them
    nao = FakeNao(load_scenario(args.scenario), laser_head=not args.no_laser_head, laser_fault=args.laser_fault)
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
