"""nao_bridge in a real rclpy graph against a fake NAOqi process: topics, frames, rates, commands, loss, exit codes."""
import math
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState, LaserScan, Range
from std_srvs.srv import Trigger

from fake_naoqi import start_fake_naoqi
from nao_foql_sim.laser import LaserSpec
from nao_foql_sim.robot_model import JOINT_NAMES

MODULE = 'nao_foql_sim.nao_bridge_node'
SPEC = LaserSpec()


def bridge_args(port, *overrides):
    args = ['--ros-args', '-p', 'nao_ip:=127.0.0.1', '-p', f'nao_port:={port}', '-p', 'use_sim_time:=false']
    for override in overrides:
        args += ['-p', override]
    return args


def start_bridge(graph, port, *overrides):
    return graph.start_module('nao_bridge', MODULE, *bridge_args(port, *overrides))


def median_period(messages):
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in messages]
    return float(np.median(np.diff(stamps)))


def wait_for_log(graph, process, text, timeout=20.0):
    graph.spin_until(lambda: text in process.log_tail(200), timeout, f'"{text}" in the {process.name} log')


def test_topics_frames_rates_commands_and_shutdown(ros_graph, fake_naoqi_process):
    odometry = ros_graph.subscribe('/odom', Odometry)
    joints = ros_graph.subscribe('/joint_states', JointState)
    scans = ros_graph.subscribe('/scan', LaserScan, qos_profile_sensor_data)
    sonar_right = ros_graph.subscribe('sonar/right', Range)
    bridge = start_bridge(ros_graph, fake_naoqi_process.port)
    ros_graph.spin_until(lambda: len(odometry) >= 41 and len(joints) >= 21 and len(scans) >= 21 and sonar_right,
                         30.0, '2 s of every output')

    odom = odometry[-1]
    assert (odom.header.frame_id, odom.child_frame_id) == ('odom', 'base_link')
    assert abs(odom.pose.pose.position.x) < 1e-5 and abs(odom.pose.pose.position.y) < 1e-5
    assert odom.pose.pose.orientation.w == pytest.approx(1.0, abs=1e-6)
    assert list(joints[-1].name) == list(JOINT_NAMES) and len(joints[-1].position) == len(JOINT_NAMES)
    scan = scans[-1]
    assert scan.header.frame_id == 'laser' and len(scan.ranges) == SPEC.beam_count == 667
    assert (scan.angle_min, scan.angle_increment) == pytest.approx((SPEC.angle_min, math.radians(0.36)))
    assert (scan.range_min, scan.range_max) == pytest.approx((0.02, 5.6))
    ranges = np.array(scan.ranges)
    assert np.isfinite(ranges).sum() > 600   # the fake room's walls return on nearly every beam
    nearest = int(np.nanargmin(ranges))                                  # the paper's cylinder at (0.595, -0.01)
    assert ranges[nearest] == pytest.approx(math.hypot(0.595, 0.01) - 0.05, abs=0.003)
    assert SPEC.angle_min + nearest * SPEC.angle_increment == pytest.approx(math.atan2(-0.01, 0.595), abs=0.02)
    assert sonar_right[-1].header.frame_id == 'RSonar_frame' and sonar_right[-1].radiation_type == Range.ULTRASOUND
    assert median_period(odometry[-40:]) == pytest.approx(1 / 20, rel=0.25)
    assert median_period(joints[-20:]) == pytest.approx(1 / 10, rel=0.25)
    assert median_period(scans[-20:]) == pytest.approx(1 / 10, rel=0.25)

    commands = ros_graph.node.create_publisher(Twist, '/cmd_vel', 10)
    ros_graph.wait_for_subscriber('/cmd_vel')
    fast = Twist()
    fast.linear.x, fast.linear.y, fast.angular.z = 0.5, -0.3, 1.0
    published_at = []

    def send():
        commands.publish(fast)
        published_at.append(time.monotonic())

    sender = ros_graph.node.create_timer(0.1, send)
    ros_graph.spin_until(lambda: fake_naoqi_process.calls('ALMotion.move'), 10.0, 'a move on the fake robot')
    move = fake_naoqi_process.calls('ALMotion.move')[0]
    assert move[2:5] == pytest.approx([0.16, -0.06, 0.5], abs=1e-6)
    ros_graph.spin_until(lambda: odometry[-1].twist.twist.linear.x > 0.1, 10.0, 'the walk in /odom')

    ros_graph.node.destroy_timer(sender)
    last_sent = published_at[-1]
    ros_graph.spin_until(lambda: any(c[0] > last_sent for c in fake_naoqi_process.calls('ALMotion.stopMove')),
                         10.0, 'the watchdog stop')
    stop = next(c for c in fake_naoqi_process.calls('ALMotion.stopMove') if c[0] > last_sent)
    assert stop[0] - last_sent >= 0.49   # received after it was sent, stopped 0.5 s after it was received

    bridge.popen.send_signal(signal.SIGINT)
    assert bridge.popen.wait(timeout=20) == 0
    shutdown = [c[1] for c in fake_naoqi_process.calls() if c[0] > stop[0]]
    assert shutdown == ['ALMotion.stopMove', 'ALLaser.laserOFF', 'ALSonar.unsubscribe']


def test_a_lost_robot_is_reported_and_the_bridge_reconnects(ros_graph, tmp_path):
    fake = start_fake_naoqi(tmp_path / 'first')
    try:
        odometry = ros_graph.subscribe('/odom', Odometry)
        bridge = start_bridge(ros_graph, fake.port, 'reconnect_initial_s:=0.2', 'reconnect_max_s:=0.5')
        ros_graph.spin_until(lambda: len(odometry) >= 5, 30.0, '/odom')
        fake.kill()
        wait_for_log(ros_graph, bridge, 'lost the link to NAOqi')
        count = len(odometry)
        deadline = time.monotonic() + 0.5   # an observation window: nothing is published while the link is down
        ros_graph.spin_until(lambda: time.monotonic() > deadline, 5.0, 'the observation window')
        assert len(odometry) <= count + 1   # at most one sample that was already on its way
        fake = start_fake_naoqi(tmp_path / 'second', port=fake.port)
        wait_for_log(ros_graph, bridge, 'reconnected to NAOqi')
        count = len(odometry)
        ros_graph.spin_until(lambda: len(odometry) >= count + 5, 20.0, '/odom after the reconnection')
        assert fake.calls()[0][1] == 'ALMotion.stopMove'
        assert bridge.running()
    finally:
        fake.stop()


def free_port():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def run_bridge(graph, port, *overrides, timeout=60):
    return subprocess.run([sys.executable, '-m', MODULE, *bridge_args(port, *overrides)],
                          capture_output=True, text=True, timeout=timeout, env=graph.env)


def test_an_unreachable_robot_is_a_clear_error_within_the_timeout(ros_graph):
    port = free_port()
    refused = run_bridge(ros_graph, port)
    assert refused.returncode == 1
    assert f'tcp://127.0.0.1:{port}' in refused.stderr and 'unreachable' in refused.stderr

    with socket.socket() as silent:
        silent.bind(('127.0.0.1', 0))
        silent.listen(1)
        started = time.monotonic()
        mute = run_bridge(ros_graph, silent.getsockname()[1], 'connect_timeout_s:=1.0')
        elapsed = time.monotonic() - started
    assert mute.returncode == 1 and 'no answer within 1 s' in mute.stderr
    assert elapsed < 30.0   # gave up on its own (Python start-up included), did not hang


@pytest.mark.parametrize('override, named', [
    ('nao_ip:=""', 'nao_ip'),
    ('max_forward_mps:=-0.1', 'max_forward_mps'),
    ('scan_source:=lidar', 'scan_source'),
    ('use_sim_time:=true', 'use_sim_time'),
    ('nao_port:=70000', 'nao_port'),                     # outside its descriptor's range
    ('posture_speed:=0.0', 'posture_speed'),             # in the range [0, 1], refused by the rule (0, 1]
    ('reconnect_max_s:=0.1', 'reconnect_max_s'),         # below reconnect_initial_s (0.5)
    ('odom_rate_hz:=fast', 'odom_rate_hz'),              # wrong type
])
def test_refuses_bad_parameters_with_exit_code_2(ros_graph, override, named):
    result = run_bridge(ros_graph, 9559, override)
    assert result.returncode == 2
    assert named in result.stderr


def test_a_nao_without_laser_head_needs_scan_source_none(ros_graph, tmp_path):
    fake = start_fake_naoqi(tmp_path, laser_head=False)
    try:
        refused = run_bridge(ros_graph, fake.port)
        assert refused.returncode == 1 and 'ALLaser' in refused.stderr and 'scan_source:=none' in refused.stderr
        odometry = ros_graph.subscribe('/odom', Odometry)
        start_bridge(ros_graph, fake.port, 'scan_source:=none')
        ros_graph.spin_until(lambda: len(odometry) >= 3, 30.0, '/odom without a laser head')
        assert ros_graph.node.count_publishers('/scan') == 0
    finally:
        fake.stop()


RUNTIME_PARAMETERS = {'shutdown_posture', 'rest_on_shutdown'}
RCLPY_PARAMETERS = {'use_sim_time', 'start_type_description_service'}   # every rclpy node has these


def test_parameters_have_descriptors_and_only_the_shutdown_actions_change_at_runtime(ros_graph, fake_naoqi_process):
    from rcl_interfaces.srv import DescribeParameters, ListParameters
    odometry = ros_graph.subscribe('/odom', Odometry)
    bridge = start_bridge(ros_graph, fake_naoqi_process.port)
    ros_graph.spin_until(lambda: len(odometry) >= 3, 30.0, '/odom')
    names = [name for name in ros_graph.call(ListParameters, '/nao_bridge/list_parameters',
                                             ListParameters.Request()).result.names if name not in RCLPY_PARAMETERS]
    descriptors = ros_graph.call(DescribeParameters, '/nao_bridge/describe_parameters',
                                 DescribeParameters.Request(names=names)).descriptors
    assert len(descriptors) == 29 and all(d.description for d in descriptors)
    assert {d.name for d in descriptors if not d.read_only} == RUNTIME_PARAMETERS
    port = next(d for d in descriptors if d.name == 'nao_port')
    assert (port.integer_range[0].from_value, port.integer_range[0].to_value) == (1, 65535)

    (refused,) = ros_graph.set_parameters('nao_bridge', max_forward_mps=0.3)
    assert not refused.successful and 'read-only' in refused.reason
    (refused,) = ros_graph.set_parameters('nao_bridge', use_sim_time=True)
    assert not refused.successful and 'wall time' in refused.reason
    (refused,) = ros_graph.set_parameters('nao_bridge', shutdown_posture=3)
    assert not refused.successful
    (accepted,) = ros_graph.set_parameters('nao_bridge', shutdown_posture='Crouch')
    assert accepted.successful
    assert ros_graph.get_parameters('nao_bridge', 'shutdown_posture', 'use_sim_time', 'max_forward_mps') == \
        {'shutdown_posture': 'Crouch', 'use_sim_time': False, 'max_forward_mps': pytest.approx(0.16)}

    before_stop = time.monotonic()
    bridge.popen.send_signal(signal.SIGINT)
    assert bridge.popen.wait(timeout=20) == 0
    shutdown = [c[1:] for c in fake_naoqi_process.calls() if c[0] > before_stop]
    assert shutdown[:2] == [['ALMotion.stopMove'], ['ALRobotPosture.goToPosture', 'Crouch', 0.5]]


def test_a_rested_robot_holds_commands_until_nao_wake_up_is_called(ros_graph, fake_naoqi_process):
    bridge = start_bridge(ros_graph, fake_naoqi_process.port)
    odometry = ros_graph.subscribe('/odom', Odometry)
    ros_graph.spin_until(lambda: odometry, 20.0, '/odom')
    fake_naoqi_process.control().rest()   # the chest button
    wait_for_log(ros_graph, bridge, 'the robot is resting')
    rested_at = time.monotonic()
    commands = ros_graph.node.create_publisher(Twist, '/cmd_vel', 10)
    ros_graph.wait_for_subscriber('/cmd_vel')
    walk = Twist()
    walk.linear.x = 0.1
    sender = ros_graph.node.create_timer(0.1, lambda: commands.publish(walk))
    wait_for_log(ros_graph, bridge, 'commands are held: the robot is resting')
    assert not [c for c in fake_naoqi_process.calls() if c[0] > rested_at and c[1] in ('ALMotion.move',
                                                                                       'ALMotion.wakeUp')]
    # waking a robot that is awake changes nothing (ALMotion.wakeUp), so the request may be sent again
    response = ros_graph.call(Trigger, '/nao/wake_up', Trigger.Request(), timeout=60.0, idempotent=True)
    assert response.success, response.message
    ros_graph.spin_until(lambda: any(c[0] > rested_at for c in fake_naoqi_process.calls('ALMotion.move')), 10.0,
                         'a move once awake')
    ros_graph.node.destroy_timer(sender)


def test_a_wake_up_that_cannot_be_done_is_answered_and_the_bridge_goes_on(ros_graph, tmp_path):
    fake = start_fake_naoqi(tmp_path)
    try:
        bridge = start_bridge(ros_graph, fake.port, 'reconnect_initial_s:=5.0', 'reconnect_max_s:=5.0')
        wait_for_log(ros_graph, bridge, 'connected to NAOqi')
        fake.kill()
        wait_for_log(ros_graph, bridge, 'lost the link')
        # with no link every wake-up is refused alike, so the request may be sent again (RosGraph.call)
        response = ros_graph.call(Trigger, '/nao/wake_up', Trigger.Request(), timeout=60.0, idempotent=True)
        assert not response.success and 'no link to NAOqi' in response.message
        wait_for_log(ros_graph, bridge, '/nao/wake_up: no link to NAOqi')
        assert bridge.popen.poll() is None   # a refused wake-up is an answer, not a crash
    finally:
        fake.stop()
