"""The live_view node alone: topics that appear later, get a second type or vanish; the address it binds to;
bringup's --foxglove flags."""
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from foxglove_client import FoxgloveClient

REPO = Path(__file__).resolve().parents[2]
BRINGUP = REPO / 'scripts' / 'bringup.py'
INT32_PUBLISHER = '''
import rclpy, time
from std_msgs.msg import Int32
rclpy.init(); node = rclpy.create_node("int32_peer"); publisher = node.create_publisher(Int32, "/late", 10)
while True:
    publisher.publish(Int32(data=7)); rclpy.spin_once(node, timeout_sec=0.1)
'''


def free_port():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


@pytest.mark.slow
def test_late_retyped_doubly_typed_and_vanished_topics(ros_graph):
    port = free_port()
    node = ros_graph.start_module('live_view', 'nao_live_view.live_view_node', '--ros-args', '-p', f'port:={port}',
                                  '-p', 'host:=0.0.0.0', '-p', 'rediscover_period_s:=0.2')
    client = FoxgloveClient(f'ws://127.0.0.1:{port}', timeout=30.0)   # 0.0.0.0 serves loopback too
    client.wait_for_channels(['/rosout'], timeout=30.0)
    assert '/late' not in client.channels

    publisher = ros_graph.node.create_publisher(String, '/late', 10)  # a topic that appears later
    assert client.wait_for_channels(['/late'])['/late']['schemaName'] == 'std_msgs/msg/String'
    client.subscribe('/late')
    ros_graph.wait_for_subscriber('/late')
    publisher.publish(String(data='hello'))
    assert deserialize_message(client.messages('/late', 1, timeout=20.0)[0].payload, String).data == 'hello'

    peer = ros_graph.start('int32_peer', ['python', '-c', INT32_PUBLISHER])   # a second type on the topic
    client.wait_for(lambda: '/late' not in client.channels, 30.0, '/late unadvertised')
    log = lambda: Path(node.log_path).read_text()  # noqa: E731
    ros_graph.spin_until(lambda: 'not relayed until it has one' in log(), 10.0, 'the two-types warning')

    ros_graph.node.destroy_publisher(publisher)                       # one type again: Int32
    channel = client.wait_for_channels(['/late'], timeout=30.0)['/late']
    assert channel['schemaName'] == 'std_msgs/msg/Int32'
    peer.stop()                                                       # no publisher at all: it vanishes
    client.wait_for(lambda: '/late' not in client.channels, 30.0, '/late unadvertised')
    ros_graph.spin_until(lambda: 'has no publisher any more' in log(), 10.0, 'the vanished line')
    assert 'the protocol has no authentication' in log()
    assert 'Traceback' not in log()
    assert 'Error' not in log()      # the SDK's callbacks raise into its own log (on_unsubscribe was missing)
    client.close()
    assert node.stop() == 0


def test_foxglove_options_go_with_the_flag():
    result = subprocess.run([sys.executable, str(BRINGUP), '--foxglove-port', '9000'], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 2 and '--foxglove-port and --foxglove-host go with --foxglove' in result.stderr


@pytest.mark.slow
def test_a_port_in_use_stops_bringup_naming_live_view_and_another_host_is_warned_about(ros_graph, tmp_path):
    with socket.socket() as taken:
        taken.bind(('0.0.0.0', 0))
        taken.listen()
        port = taken.getsockname()[1]
        bringup = ros_graph.start('bringup', [
            sys.executable, str(BRINGUP), '--nodes', 'live_view', '--foxglove', '--foxglove-host', '0.0.0.0',
            '--foxglove-port', str(port), '--domain-id', str(ros_graph.domain_id), '--run-dir', str(tmp_path / 'run'),
            '--timeout', '60'])
        bringup.may_exit = True
        assert ros_graph.wait_for_exit(bringup, 60.0) == 1
    out = bringup.log_tail(80)
    assert 'warning: the Foxglove WebSocket server listens on 0.0.0.0' in out and 'no authentication' in out
    assert 'node live_view died with exit code 2' in out and 'Address already in use' in out


@pytest.mark.parametrize('assignment, named', [('executor:=fast', 'executor must be one of'),
                                               ('tf_topic:=tf', 'tf_topic must be an absolute topic name'),
                                               ('port:=70000', 'port')])
def test_a_bad_parameter_stops_the_node_with_exit_code_2_naming_it(tmp_path, assignment, named):
    env = dict(os.environ, ROS_LOG_DIR=str(tmp_path), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    result = subprocess.run([sys.executable, '-m', 'nao_live_view.live_view_node', '--ros-args', '-p', assignment,
                             '-p', 'port:=0' if not assignment.startswith('port') else 'host:=127.0.0.1'],
                            capture_output=True, text=True, timeout=60, env=env)
    assert result.returncode == 2, result.stderr
    assert named in result.stderr
