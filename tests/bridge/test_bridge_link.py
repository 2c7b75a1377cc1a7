"""RobotLink against a fake NAOqi in this process: start-up, commands, watchdog, outputs, reconnection, shutdown."""
import math
import socket
import threading
import time

import numpy as np
import pytest

from fake_naoqi import DEFAULT_WORLD_OFFSET, InProcessFakeNaoqi
from link_helpers import Recorder, names_of, wait_for
from nao_foql_sim.laser import LaserSpec
from nao_foql_sim.naoqi_client import ConnectionSettings, NaoqiError, NaoqiUnreachable
from nao_foql_sim.naoqi_link import Backoff, LinkConfig, RobotLink, pose_in_origin_frame
from nao_foql_sim.robot_model import JOINT_NAMES
from nao_foql_sim.walker import WalkLimits

SPEC = LaserSpec()
PAPER_CYLINDER = (0.595, -0.01, 0.05)   # paper_two_obstacles.yaml; the robot starts at the origin facing +x


@pytest.fixture
def running(fake_robot, make_link):
    """A connected, running link on the in-process fake."""
    recorder = Recorder()
    link = make_link(fake_robot, recorder, reconnect_initial_s=0.1, reconnect_max_s=0.2)
    link.connect()
    link.start()
    return fake_robot, link, recorder


def test_start_up_stops_wakes_stands_and_switches_the_sensors_on(fake_robot, make_link):
    link = make_link(fake_robot, Recorder())
    link.connect()
    calls = names_of(fake_robot.nao.call_log())
    assert calls[0] == 'ALMotion.stopMove'
    expected = ['ALMotion.wakeUp', 'ALRobotPosture.goToPosture', 'ALMotion.moveInit', 'ALMotion.setAngles',
                'ALLaser.setOpeningAngle', 'ALLaser.setDetectingLength', 'ALLaser.laserON', 'ALSonar.subscribe']
    assert [name for name in calls if name in expected] == expected
    state = fake_robot.nao.state()
    assert state['awake'] and state['posture'] == 'StandInit' and state['laser_on']
    assert state['sonar_subscribers'] == ['nao_bridge']


def test_without_wake_up_the_robot_is_left_as_it_is(fake_robot, make_link):
    link = make_link(fake_robot, Recorder(), wake_up_on_start=False)
    link.connect()
    calls = names_of(fake_robot.nao.call_log())
    assert 'ALMotion.wakeUp' not in calls and 'ALRobotPosture.goToPosture' not in calls
    assert not fake_robot.nao.state()['awake']


def test_commands_are_clamped_to_the_walking_limits_and_sent_with_the_max_step_gait(running):
    fake, link, _ = running
    link.command(1.0, 0.5, 2.0)
    wait_for(lambda: any(c[1] == 'ALMotion.move' for c in fake.nao.call_log()), what='a move')
    link.command(-1.0, -0.5, -2.0)
    wait_for(lambda: len([c for c in fake.nao.call_log() if c[1] == 'ALMotion.move']) >= 2, what='two moves')
    first, second = [c[2:] for c in fake.nao.call_log() if c[1] == 'ALMotion.move'][:2]
    limits = WalkLimits()
    assert first[:3] == pytest.approx([limits.max_forward, limits.max_sideways, limits.max_turn], abs=1e-6)
    assert second[:3] == pytest.approx([-limits.max_backward, -limits.max_sideways, -limits.max_turn], abs=1e-6)
    assert first[3] == [['MaxStepX', 0.08], ['MaxStepY', 0.16], ['MaxStepTheta', 0.524]]   # the robot's maxima


def test_without_the_max_step_gait_move_gets_no_config(fake_robot, make_link):
    link = make_link(fake_robot, Recorder(), max_step_gait=False)
    link.connect()
    link.start()
    link.command(0.1, 0.0, 0.0)
    wait_for(lambda: any(c[1] == 'ALMotion.move' for c in fake_robot.nao.call_log()), what='a move')
    link.close()
    move = next(c for c in fake_robot.nao.call_log() if c[1] == 'ALMotion.move')
    assert move[2:] == pytest.approx([0.1, 0.0, 0.0], abs=1e-6)


def test_a_zero_command_stops_the_walk_at_once(running):
    fake, link, recorder = running
    link.command(0.1, 0.0, 0.0)
    wait_for(lambda: fake.nao.state()['velocity'][0] > 0.0, what='walking')
    stop_event = threading.Event()

    def keep_commanding_zero():
        while not stop_event.is_set():
            link.command(0.0, 0.0, 0.0)
            time.sleep(0.05)

    sender = threading.Thread(target=keep_commanding_zero)
    sender.start()
    try:
        wait_for(lambda: fake.nao.state()['velocity'] == [0.0, 0.0, 0.0], what='the stop')
        calls = names_of(fake.nao.call_log())
        last_move = max(i for i, name in enumerate(calls) if name == 'ALMotion.move')
        assert 'ALMotion.stopMove' in calls[last_move:]
    finally:
        stop_event.set()
        sender.join()
    assert not recorder.logged('no /cmd_vel')   # stopped by the fresh zeros, not by the watchdog


def test_a_stale_command_stops_the_walk_after_the_timeout(running):
    fake, link, recorder = running
    link.command(0.1, 0.0, 0.05)
    commanded_at = time.monotonic()
    wait_for(lambda: fake.nao.state()['velocity'] == [0.0, 0.0, 0.0] and any(
        c[1] == 'ALMotion.stopMove' and c[0] > commanded_at for c in fake.nao.call_log()), what='the watchdog stop')
    stop_time = next(c[0] for c in fake.nao.call_log() if c[1] == 'ALMotion.stopMove' and c[0] > commanded_at)
    assert stop_time - commanded_at >= link.config.command_timeout_s - 0.01
    wait_for(lambda: recorder.logged('no /cmd_vel for 0.5 s'), what='the watchdog saying why')


def test_odometry_starts_at_zero_and_follows_the_robot_in_the_start_frame(running):
    fake, link, recorder = running
    wait_for(lambda: recorder.odometry_samples, what='odometry')
    _, first_pose, _ = recorder.odometry_samples[0]
    assert first_pose == pytest.approx((0.0, 0.0, 0.0), abs=1e-5)   # the FRAME_WORLD offset is subtracted
    for _ in range(8):
        link.command(0.1, 0.0, 0.3)
        time.sleep(0.1)
    walked_at = time.monotonic()
    link.command(0.0, 0.0, 0.0)
    wait_for(lambda: fake.nao.state()['velocity'] == [0.0, 0.0, 0.0], what='the stop')
    stopped_at = time.monotonic()
    wait_for(lambda: recorder.odometry_samples[-1][0] > stopped_at, what='odometry after the stop')
    _, pose, _ = recorder.odometry_samples[-1]
    truth = fake.nao.true_pose()   # room frame; the paper scenario starts at (0, 0, 0)
    assert truth[0] > 0.05 and truth[2] > 0.15
    assert pose == pytest.approx(truth, abs=1e-4)
    walking = [twist for arrived, _, twist in recorder.odometry_samples if walked_at - 0.4 < arrived < walked_at]
    assert len(walking) >= 4
    assert np.median(walking, axis=0) == pytest.approx((0.1, 0.0, 0.3), abs=0.005)   # base_link, from the poses


def test_pose_in_origin_frame_undoes_the_world_offset():
    ox, oy, oyaw = DEFAULT_WORLD_OFFSET
    forward_1m = (ox + math.cos(oyaw), oy + math.sin(oyaw), oyaw + 0.2)
    assert pose_in_origin_frame(DEFAULT_WORLD_OFFSET, forward_1m) == pytest.approx((1.0, 0.0, 0.2))
    assert pose_in_origin_frame((0, 0, 3.0), (0, 0, -3.0))[2] == pytest.approx(2 * math.pi - 6.0)


def test_joint_states_come_in_the_simulator_order_whatever_order_the_robot_uses(running):
    fake, _, recorder = running
    wait_for(lambda: recorder.joint_states, what='joint states')
    names, positions = recorder.joint_states[-1]
    assert names == JOINT_NAMES
    by_name = dict(zip(names, positions))
    robot_values = fake.nao.angles(list(JOINT_NAMES))
    assert [by_name[name] for name in JOINT_NAMES] == pytest.approx(robot_values, abs=1e-6)
    assert by_name['LShoulderPitch'] == pytest.approx(1.45, abs=1e-6)   # the fake's standing arms
    assert by_name['HeadYaw'] == pytest.approx(0.0)


def test_the_scan_sees_the_paper_cylinder_and_compensates_the_head_yaw(running):
    fake, _, recorder = running
    x, y, radius = PAPER_CYLINDER
    expected_range, expected_bearing = math.hypot(x, y) - radius, math.atan2(y, x)

    def nearest(scan):
        index = int(np.nanargmin(scan))
        return scan[index], SPEC.beam_angles()[index]

    wait_for(lambda: recorder.scans, what='a scan')
    distance, bearing = nearest(recorder.scans[-1])
    assert distance == pytest.approx(expected_range, abs=0.002)
    assert bearing == pytest.approx(expected_bearing, abs=2 * SPEC.angle_increment)

    fake.nao.set_angles(['HeadYaw'], [0.4])
    count = len(recorder.scans)
    wait_for(lambda: len(recorder.scans) >= count + 2, what='scans with the head turned')
    distance, bearing = nearest(recorder.scans[-1])
    assert distance == pytest.approx(expected_range, abs=0.002)
    assert bearing == pytest.approx(expected_bearing, abs=2 * SPEC.angle_increment)
    assert np.isnan(recorder.scans[-1][0])   # the head's opening no longer covers the far right


def test_a_tilted_head_is_reported_because_the_scan_plane_tilts_with_it(running):
    fake, _, recorder = running
    fake.nao.set_angles(['HeadPitch'], [0.2])
    wait_for(lambda: recorder.logged('HeadPitch is +0.20 rad: the scan plane is tilted'), what='the tilt warning')
    fake.nao.set_angles(['HeadPitch'], [0.0])
    wait_for(lambda: recorder.logged('head level again'), what='the level message')


def test_a_command_that_is_not_finite_is_refused(running):
    _, link, _ = running
    with pytest.raises(ValueError, match='vy must be finite'):
        link.command(0.1, math.nan, 0.0)


def test_sonars_come_left_then_right_the_obstacles_being_on_the_right(running):
    _, _, recorder = running
    wait_for(lambda: recorder.sonars, what='sonar ranges')
    left, right = recorder.sonars[-1]
    assert right < 1.0 < left   # the right sonar sees the cylinder, the left one only the room's wall


def test_a_robot_without_the_laser_head_is_refused_unless_the_scan_comes_from_elsewhere(make_link):
    fake = InProcessFakeNaoqi(laser_head=False)
    try:
        with pytest.raises(NaoqiError, match="scan_source:=none"):
            make_link(fake, Recorder()).connect()
        recorder = Recorder()
        link = make_link(fake, recorder, scan_source='none')
        link.connect()
        link.start()
        wait_for(lambda: len(recorder.odometry_samples) >= 3, what='odometry without a laser head')
        link.close()
        assert recorder.scans == []
    finally:
        fake.drop()


def free_port():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def test_a_refused_connection_is_reported_with_the_address():
    port = free_port()
    link = RobotLink(LinkConfig(connection=ConnectionSettings('127.0.0.1', port)), Recorder())
    with pytest.raises(NaoqiUnreachable, match=f'tcp://127.0.0.1:{port}.*unreachable'):
        link.connect()


def test_a_silent_endpoint_is_reported_within_the_connection_timeout():
    """A TCP port that accepts but never speaks NAOqi's protocol: connect() must give up, not hang."""
    with socket.socket() as silent:
        silent.bind(('127.0.0.1', 0))
        silent.listen(1)
        port = silent.getsockname()[1]
        settings = ConnectionSettings('127.0.0.1', port, connect_timeout_s=0.5)
        link = RobotLink(LinkConfig(connection=settings), Recorder())
        with pytest.raises(NaoqiUnreachable, match='no answer within 0.5 s'):
            link.connect()


def test_a_lost_link_stops_the_outputs_and_the_reconnection_stops_the_robot_first(running):
    fake, link, recorder = running
    wait_for(lambda: len(recorder.odometry_samples) >= 2, what='odometry')
    link.command(0.1, 0.0, 0.0)
    wait_for(lambda: fake.nao.state()['velocity'][0] > 0.0, what='walking')
    fake.drop()
    wait_for(lambda: recorder.logged('lost the link'), what='the loss being reported')
    assert recorder.logged('the robot keeps walking at its last command until the link is back')
    assert not link.connected
    with recorder.lock:
        count = len(recorder.odometry_samples)
    time.sleep(0.3)   # an observation window: nothing may be published while the link is down
    assert len(recorder.odometry_samples) == count

    fake.restart()
    wait_for(lambda: recorder.logged('reconnected'), what='the reconnection')
    assert names_of(fake.nao.call_log())[0] == 'ALMotion.stopMove'
    wait_for(lambda: len(recorder.odometry_samples) > count, what='odometry after the reconnection')
    _, pose, _ = recorder.odometry_samples[-1]
    assert pose == pytest.approx((0.0, 0.0, 0.0), abs=1e-5)   # same origin: the rebooted fake is back at the start


def test_reconnection_attempts_back_off():
    backoff = Backoff(0.5, 3.0)
    assert [backoff.next() for _ in range(5)] == [0.5, 1.0, 2.0, 3.0, 3.0]
    backoff.reset()
    assert backoff.next() == 0.5
    with pytest.raises(ValueError, match='max_s'):
        Backoff(2.0, 1.0)


def test_close_stops_and_takes_the_configured_posture_then_rests(fake_robot, make_link):
    link = make_link(fake_robot, Recorder(), shutdown_posture='Crouch', rest_on_shutdown=True)
    link.connect()
    link.start()
    link.command(0.1, 0.0, 0.0)
    wait_for(lambda: fake_robot.nao.state()['velocity'][0] > 0.0, what='walking')
    link.close()
    calls = fake_robot.nao.call_log()
    tail = names_of(calls)[names_of(calls).index('ALMotion.move'):]
    assert [name for name in tail if name != 'ALMotion.move'] == [
        'ALMotion.stopMove', 'ALRobotPosture.goToPosture', 'ALMotion.rest', 'ALLaser.laserOFF', 'ALSonar.unsubscribe']
    assert calls[-4][2] == 'Crouch'
    state = fake_robot.nao.state()
    assert not state['awake'] and not state['laser_on'] and state['velocity'] == [0.0, 0.0, 0.0]


def test_a_failing_listener_ends_the_link_thread_after_stopping_the_walk(fake_robot, make_link):
    class Failing(Recorder):
        def odometry(self, pose, twist, acquired_at):
            if fake_robot.nao.state()['velocity'][0] > 0.0:
                raise RuntimeError('listener bug')

    link = make_link(fake_robot, Failing())
    link.connect()
    link.start()
    link.command(0.1, 0.0, 0.0)
    wait_for(lambda: link.failure is not None, what='the failure')
    assert fake_robot.nao.state()['velocity'] == [0.0, 0.0, 0.0]


@pytest.mark.parametrize('options, parameter', [
    ({'scan_source': 'lidar'}, 'scan_source'),
    ({'odom_rate_hz': 0.0}, 'odom_rate_hz'),
    ({'posture_speed': 1.5}, 'posture_speed'),
    ({'reconnect_initial_s': 2.0, 'reconnect_max_s': 1.0}, 'reconnect_max_s'),
])
def test_bad_link_settings_are_refused_naming_the_parameter(options, parameter):
    with pytest.raises(ValueError, match=parameter):
        LinkConfig(connection=ConnectionSettings('127.0.0.1'), **options)


@pytest.mark.parametrize('options, parameter', [
    ({'ip': ''}, 'nao_ip'),
    ({'ip': '127.0.0.1', 'port': 70000}, 'nao_port'),
    ({'ip': '127.0.0.1', 'password': 'secret'}, 'nao_user'),
    ({'ip': '127.0.0.1', 'connect_timeout_s': -1.0}, 'connect_timeout_s'),
])
def test_bad_connection_settings_are_refused_naming_the_parameter(options, parameter):
    with pytest.raises(ValueError, match=parameter):
        ConnectionSettings(**options)


def test_credentials_switch_to_the_tls_url_of_naoqi_2_9():
    assert ConnectionSettings('10.0.0.5').url == 'tcp://10.0.0.5:9559'
    assert ConnectionSettings('10.0.0.5', 9503, user='nao', password='pw').url == 'tcps://10.0.0.5:9503'
