"""RobotLink under the faults only a real robot has (issue 18), each against the misbehaving fake NAOqi.

Each test here failed on the bridge before the change it names: URG error rows
published as free space, reconnections that stood a rested robot up, key
errors taken for a lost link, a laser head that was never checked, the feet's
pose and a world-frame velocity published as base_link odometry, hard-coded
step maxima, a blocking stopMove that froze every sensor, stamps at arrival.
"""
import math
import statistics
import time

import numpy as np
import pytest

from fake_naoqi import InProcessFakeNaoqi
from link_helpers import SPEC, Recorder, beam_of, names_of, wait_for
from nao_foql_sim.naoqi_client import NaoqiError
from nao_foql_sim.naoqi_link import HEARTBEAT_KEY

PAPER_CYLINDER_BEARING = math.atan2(-0.01, 0.595)   # paper_two_obstacles.yaml, from the start pose


def calls_since(fake, since):
    return [call for call in fake.nao.call_log() if call[0] > since]


@pytest.fixture
def start(fake_robot, make_link):
    """start(**LinkConfig options) -> (fake, link, recorder): connected and running on the in-process fake."""
    def started(fake=fake_robot, **options):
        recorder = Recorder()
        options = {'reconnect_initial_s': 0.1, 'reconnect_max_s': 0.2, **options}
        link = make_link(fake, recorder, **options)
        link.connect()
        link.start()
        return fake, link, recorder
    return started


def walk(link, fake, vx=0.1, vy=0.0, wz=0.0):
    link.command(vx, vy, wz)
    wait_for(lambda: any(fake.nao.state()['velocity']), what='walking')


# 1. URG error rows are unknown, not free ------------------------------------------------------------------
def test_a_beam_the_urg_could_not_measure_is_unknown_not_free(start):
    fake, _, recorder = start()
    cylinder = beam_of(PAPER_CYLINDER_BEARING)
    wait_for(lambda: recorder.scans, what='a scan')
    assert recorder.scans[-1][cylinder] == pytest.approx(0.545, abs=0.003)
    fake.nao.error_sector = (PAPER_CYLINDER_BEARING - 0.05, PAPER_CYLINDER_BEARING + 0.05)   # a black cylinder
    count = recorder.count('scan')
    wait_for(lambda: recorder.count('scan') >= count + 2, what='scans of the black cylinder')
    assert math.isnan(recorder.scans[-1][cylinder])   # REP 117: an erroneous reading is NaN, never +inf


def test_the_missing_row_value_can_be_no_return_when_asked(start):
    fake, _, recorder = start(missing_beam_value='inf')
    fake.nao.error_sector = (PAPER_CYLINDER_BEARING - 0.05, PAPER_CYLINDER_BEARING + 0.05)
    count = recorder.count('scan')
    wait_for(lambda: recorder.count('scan') >= count + 2, what='scans')
    assert recorder.scans[-1][beam_of(PAPER_CYLINDER_BEARING)] == math.inf


# 2. a reconnection neither wakes nor stands the robot; a rested robot stays rested ------------------------
def test_a_reconnection_stops_and_resubscribes_but_does_not_wake_or_stand_the_robot(start):
    fake, link, recorder = start()
    walk(link, fake)
    fake.drop()
    wait_for(lambda: recorder.logged('lost the link'), what='the loss')
    dropped_at = time.monotonic()
    fake.restore()
    wait_for(lambda: recorder.logged('reconnected'), what='the reconnection')
    after = names_of(calls_since(fake, dropped_at))
    assert after[0] == 'ALMotion.stopMove'
    assert 'ALMotion.wakeUp' not in after and 'ALRobotPosture.goToPosture' not in after
    assert 'ALMotion.moveInit' not in after and 'ALMotion.setAngles' not in after   # nothing moves, not the head
    assert {'ALLaser.laserON', 'ALSonar.subscribe'} <= set(after)


def test_a_robot_rested_while_the_link_was_down_is_not_woken_until_asked(start):
    fake, link, recorder = start()
    wait_for(lambda: recorder.odometry_samples, what='odometry')
    fake.drop()
    wait_for(lambda: recorder.logged('lost the link'), what='the loss')
    fake.nao.rest()   # the operator pressed the chest button meanwhile
    dropped_at = time.monotonic()
    fake.restore()
    wait_for(lambda: recorder.logged('the robot is resting'), what='the resting robot being reported')
    link.command(0.1, 0.0, 0.0)
    wait_for(lambda: recorder.logged('commands are held'), what='the held command being reported')
    assert 'ALMotion.wakeUp' not in names_of(calls_since(fake, dropped_at))
    assert 'ALMotion.move' not in names_of(calls_since(fake, dropped_at))
    assert not fake.nao.state()['awake']

    result = link.wake_up(timeout_s=10.0)
    assert result == (True, 'the robot is awake and standing (wakeUp, StandInit, moveInit)')
    woken = names_of(calls_since(fake, dropped_at))
    assert woken.index('ALMotion.wakeUp') < woken.index('ALRobotPosture.goToPosture') < woken.index('ALMotion.moveInit')
    walk(link, fake)   # commands move it again once it is awake


def test_a_robot_that_rests_while_walking_is_held_and_not_stood_up(start):
    fake, link, recorder = start()
    walk(link, fake)
    fake.nao.rest()   # a fall: the fall manager rests the robot
    rested_at = time.monotonic()
    wait_for(lambda: recorder.logged('the robot is resting'), what='the rest being noticed')
    for _ in range(5):
        link.command(0.1, 0.0, 0.0)
        time.sleep(0.05)
    assert not {'ALMotion.move', 'ALMotion.wakeUp'} & set(names_of(calls_since(fake, rested_at)))


def test_wake_up_without_a_link_says_so(start):
    fake, link, recorder = start()
    fake.drop()
    wait_for(lambda: recorder.logged('lost the link'), what='the loss')
    ok, message = link.wake_up(timeout_s=5.0)
    assert not ok and 'no link to NAOqi' in message


# 2. a key error is a sensor fault, not a lost link ----------------------------------------------------------
def test_a_missing_memory_key_stops_the_robot_as_a_sensor_fault_and_keeps_the_link(start):
    fake, link, recorder = start()
    walk(link, fake)
    fake.nao.laser_fault = 'no_value_key'
    wait_for(lambda: recorder.logged('sensor fault: scan'), what='the sensor fault')
    wait_for(lambda: fake.nao.state()['velocity'] == [0.0, 0.0, 0.0], what='the stop')
    faulted_at = time.monotonic()
    odometry = recorder.count('odometry')
    for _ in range(5):
        link.command(0.1, 0.0, 0.0)
        time.sleep(0.05)
    assert not recorder.logged('lost the link') and link.connected
    assert recorder.count('odometry') > odometry   # the other sensors go on
    assert 'ALMotion.move' not in names_of(calls_since(fake, faulted_at))
    scans = recorder.count('scan')
    time.sleep(0.3)   # an observation window: no scan is made up while the laser is faulty
    assert recorder.count('scan') == scans

    fake.nao.laser_fault = ''
    wait_for(lambda: recorder.logged('scan reads again'), what='the recovery')
    walk(link, fake)


def test_a_malformed_array_is_a_sensor_fault_too(start):
    fake, link, recorder = start()
    original = fake.nao.laser_value
    fake.nao.laser_value = lambda: [[1, 2]] * 3
    try:
        wait_for(lambda: recorder.logged('sensor fault: scan'), what='the sensor fault')
        assert not recorder.logged('lost the link')
    finally:
        fake.nao.laser_value = original


def test_a_laser_head_that_goes_quiet_is_a_sensor_fault(start):
    fake, link, recorder = start()
    walk(link, fake)
    fake.nao.laser_fault = 'no_returns'
    wait_for(lambda: recorder.logged('sensor fault: scan: no return from the laser head for 1 s'),
             what='the quiet laser being reported')
    wait_for(lambda: fake.nao.state()['velocity'] == [0.0, 0.0, 0.0], what='the stop')


# 3. the laser head is checked at start -----------------------------------------------------------------------
@pytest.mark.parametrize('fault, message', [
    ('no_value_key', 'no Device/Laser/Value'),
    ('no_returns', 'no return from the laser head within 1 s'),
])
def test_a_laser_service_without_a_working_laser_head_is_refused(make_link, fault, message):
    fake = InProcessFakeNaoqi(laser_fault=fault)
    try:
        started = time.monotonic()
        with pytest.raises(NaoqiError, match=message):
            make_link(fake, Recorder()).connect()
        assert time.monotonic() - started < 5.0
    finally:
        fake.close()


def test_a_laser_that_stays_switched_off_is_refused(fake_robot, make_link, monkeypatch):
    original = fake_robot.nao.set_laser
    monkeypatch.setattr(fake_robot.nao, 'set_laser', lambda on=None, **rest: original(**rest))
    with pytest.raises(NaoqiError, match='Device/Laser/LaserEnable is false'):
        make_link(fake_robot, Recorder()).connect()


# 4. odometry of the torso, twist in base_link, limits from the robot ------------------------------------------
def test_odometry_follows_the_torso_while_walking_not_the_feet(start):
    fake, link, recorder = start()
    truth_at_sample = []
    original = recorder.odometry

    def odometry(pose, twist, acquired_at):
        original(pose, twist, acquired_at)
        truth_at_sample.append((pose, fake.nao.true_pose()))

    recorder.odometry = odometry
    walk(link, fake, vx=0.16)
    started = len(truth_at_sample)
    deadline = time.monotonic() + 1.2
    while time.monotonic() < deadline:
        link.command(0.16, 0.0, 0.0)
        time.sleep(0.05)
    walking = truth_at_sample[started + 2:]
    assert len(walking) >= 10
    errors = [math.hypot(pose[0] - truth[0], pose[1] - truth[1]) for pose, truth in walking]
    assert max(errors) < 0.01   # the feet lag the torso by up to a step (0.08 m at 0.16 m/s)


def test_the_twist_is_in_base_link_whatever_the_world_frame_is(start):
    fake, link, recorder = start()   # FRAME_WORLD is turned 0.7 rad from the start pose
    walk(link, fake, vx=0.1)
    deadline = time.monotonic() + 0.8
    while time.monotonic() < deadline:
        link.command(0.1, 0.0, 0.0)
        time.sleep(0.05)
    twists = np.array([twist for _, _, twist in recorder.odometry_samples[-6:]])
    # The frame: straight ahead in base_link, not (0.1 cos 0.7, 0.1 sin 0.7) = (0.076, 0.064) of the turned world.
    assert np.all(np.abs(twists[:, 1]) < 0.005) and np.all(np.abs(twists[:, 2]) < 0.005), twists
    # The speed: a difference of poses 0.2 s apart stamped at the calls' midpoints, so a loaded machine's
    # jitter shows in single samples (one CI run: 0.081); their median is the walk's 0.1 m/s.
    assert float(np.median(twists[:, 0])) == pytest.approx(0.1, abs=0.01), twists


def test_the_step_maxima_come_from_the_robot_and_cap_the_speed_limits(fake_robot, start):
    fake_robot.nao.move_config_max = [['MaxStepX', 0.06], ['MaxStepY', 0.14], ['MaxStepTheta', 0.4],
                                      ['MaxStepFrequency', 1.0], ['StepHeight', 0.04]]
    fake, link, recorder = start()
    assert recorder.logged('max_forward_mps 0.16 m/s is beyond what the robot allows (0.12 m/s')
    link.command(1.0, 1.0, 1.0)
    wait_for(lambda: any(c[1] == 'ALMotion.move' for c in fake.nao.call_log()), what='a move')
    move = next(c[2:] for c in fake.nao.call_log() if c[1] == 'ALMotion.move')
    assert move[:3] == pytest.approx([0.12, 0.04, 0.4], abs=1e-6)   # 0.06/0.5, (0.14-0.10)/1.0, 0.4/1.0
    assert move[3] == [['MaxStepX', 0.06], ['MaxStepY', 0.14], ['MaxStepTheta', 0.4]]


# 5. a blocking stopMove, slow replies, stamps at acquisition ---------------------------------------------------
def test_a_blocking_stop_move_does_not_freeze_the_sensors(start):
    fake, link, recorder = start()
    walk(link, fake)
    fake.nao.stop_move_delay_s = 1.0
    link.command(0.0, 0.0, 0.0)
    wait_for(lambda: any(c[1] == 'ALMotion.stopMove' for c in fake.nao.call_log()[-20:]), what='the stop')
    count = recorder.count('odometry')
    time.sleep(0.6)   # an observation window inside the 1 s stopMove
    assert recorder.count('odometry') >= count + 6   # 20 Hz goes on while the walk finishes


def test_scans_are_stamped_when_the_robot_took_them_not_when_they_arrived(start):
    """The stamp is the midpoint of the call's round trip. The fake, its latency relay and this test's executor
    share one interpreter with the link, so on a loaded machine one leg of a call waits for the GIL: with a
    0.2 s round trip a correct bridge's stamps came 0.03-0.12 s from the sample (median up to 0.06 s) while a
    fresh clone's suite ran beside it. With 0.4 s a stamp taken at the request or at arrival is 0.2 s off,
    twice the 0.1 s allowed for the median here (0.6 s does not connect: libqi's 2 s handshake)."""
    round_trip_s = 0.4
    fake = InProcessFakeNaoqi(round_trip_s=round_trip_s)
    try:
        _, _, recorder = start(fake)
        sampled = []
        original = fake.nao.laser_value

        def laser_value():
            # the middle of the fake's service: it raycasts 667 beams after it samples the pose, which a NAO
            # (ALMemory hands back a stored scan) does not
            started = time.monotonic()
            rows = original()
            sampled.append((started + time.monotonic()) / 2.0)
            return rows

        fake.nao.laser_value = laser_value
        wait_for(lambda: recorder.count('scan') >= 6, what='scans', timeout=60.0)
        with recorder.lock:
            arrivals = list(recorder.acquired['scan'][-5:])
        offsets = []
        for arrival, acquired in arrivals:
            taken = min(sampled, key=lambda t: abs(t - acquired))
            offsets.append(abs(acquired - taken))
            assert arrival - taken > round_trip_s / 2 - 0.1        # arrival is half a round trip later
        assert float(np.median(offsets)) < round_trip_s / 4, offsets
    finally:
        fake.close()


def test_a_command_goes_out_while_sensor_replies_are_still_on_their_way(start):
    """With 0.4 s of round trip a serial link makes a command wait for the reads in flight (>= 0.4 s)."""
    fake = InProcessFakeNaoqi(round_trip_s=0.4)
    try:
        _, link, recorder = start(fake)
        wait_for(lambda: recorder.count('scan') >= 2, what='scans over the slow link')
        delays = []
        for index in range(4):
            commanded_at = time.monotonic()
            link.command(0.05 + 0.01 * index, 0.0, 0.0)
            wait_for(lambda: any(c[1] == 'ALMotion.move' and c[0] > commanded_at for c in fake.nao.call_log()),
                     what='the move')
            delays.append(next(c[0] for c in fake.nao.call_log()
                               if c[1] == 'ALMotion.move' and c[0] > commanded_at) - commanded_at)
            time.sleep(0.13)
        assert statistics.median(delays) < 0.3   # half a round trip (0.2 s) to reach the robot
    finally:
        link.close()
        fake.close()


# 6. the heartbeat the robot's watchdog reads --------------------------------------------------------------------
def test_the_link_beats_a_heartbeat_into_almemory(start):
    fake, _, _ = start()
    wait_for(lambda: HEARTBEAT_KEY in fake.nao.state()['inserted'], what='a heartbeat')
    first = fake.nao.state()['inserted'][HEARTBEAT_KEY]
    wait_for(lambda: fake.nao.state()['inserted'][HEARTBEAT_KEY] != first, what='the next beat')


def test_a_scan_of_nan_rows_keeps_every_beam_unknown():
    from nao_foql_sim.naoqi_laser import laser_head_ranges
    ranges = laser_head_ranges(np.zeros((769, 4)), SPEC, (SPEC.angle_min, SPEC.angle_max))
    assert np.isnan(ranges).all()
    ranges = laser_head_ranges(np.zeros((769, 4)), SPEC, (SPEC.angle_min, SPEC.angle_max), missing=math.inf)
    assert np.isinf(ranges[1:-1]).all()
