"""The live view on the whole graph: `bringup.py --foxglove` on a free port, read by Foxglove-protocol clients.

One graph for the module (bringup at real-time factor 1, as a user watches
it); the clients speak the Foxglove WebSocket protocol (subprotocol
foxglove.sdk.v1, scripts/foxglove_client.py). The first client connects
before the graph is up (it retries), as a user who opens Foxglove first.
"""
import os
import signal
import socket
import sys
import time
from pathlib import Path

import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String

from foxglove_client import FoxgloveClient
from nao_foql_sim.robot_model import urdf_path
from nao_live_view.ros2_schema import message_definition
from protobuf_reader import frame_transforms
from rosgraph import RosGraph

REPO = Path(__file__).resolve().parents[2]
BRINGUP = REPO / 'scripts' / 'bringup.py'
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
GRAPH_TOPICS = {
    '/scan', '/odom', '/joint_states', '/clock', '/sim/ground_truth', '/sim/status', '/robot_description',
    '/slam/pose', '/slam/landmarks', '/slam/landmark_markers', '/slam/particles', '/slam/map_to_odom',
    '/foql/alert', '/foql/local_map', '/foql/monitor/checked', '/foql/goal', '/foql/goal_status', '/foql/path',
    '/foql/stats', '/cmd_vel_nav', '/fpi/error', '/cmd_vel', '/safety_stop/state', '/goal_pose',
    '/foql/local_map/moving', '/foql/yield', '/sim/obstacles'}
"""README's node graph: every topic a node publishes (and bringup's /goal_pose)."""
BACKLOG = 64
STALL_S = 8.0
BLOB_BYTES = 200_000
"""The kernel buffers about 4 MB of a stalled connection (tcp_wmem) before the server's per-client backlog
(BACKLOG messages here) fills; the graph's channels carry about 0.5 MB/s, and the probe adds 2 MB/s
(/bench/blob, BLOB_BYTES at 10 Hz) so that the stall overflows them within STALL_S however slow the graph."""


def free_port():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


class LiveGraph:
    def __init__(self, graph, run_dir):
        self.graph, self.port = graph, free_port()
        self.url = f'ws://127.0.0.1:{self.port}'
        self.bringup = graph.start('bringup', [
            sys.executable, str(BRINGUP), '--quiet', '--domain-id', str(graph.domain_id), '--run-dir', str(run_dir),
            '--real-time-factor', '1', '--timeout', '240', '--foxglove', '--foxglove-port', str(self.port),
            '--param', f'live_view:message_backlog_size:={BACKLOG}'])
        self.bringup.may_exit = True
        self.run_dir = run_dir

    def node_log(self, name):
        path = self.run_dir / f'{name}.log'
        return path.read_text() if path.exists() else ''


@pytest.fixture(scope='module')
def live(tmp_path_factory):
    work = tmp_path_factory.mktemp('live_view')
    graph = RosGraph(work)
    try:
        live = LiveGraph(graph, work / 'run')
        # The client starts before the graph: it retries until the server is up.
        live.first_client = FoxgloveClient(live.url, timeout=90.0)
        yield live
        live.first_client.close()
        live.bringup.popen.send_signal(signal.SIGINT)
        code = graph.wait_for_exit(live.bringup, 60.0)
        assert code == 0, live.bringup.log_tail(40)
        assert 'live_view exited' not in live.bringup.log_tail(40)
    finally:
        graph.close()


def raw_messages(graph, topic, msg_type, qos):
    received = []
    graph.node.create_subscription(msg_type, topic, received.append, qos, raw=True)
    return received


@pytest.mark.slow
def test_every_graph_topic_is_a_channel_and_scan_and_path_arrive_as_the_nodes_published_them(live):
    client, graph = live.first_client, live.graph
    channels = client.wait_for_channels(GRAPH_TOPICS, timeout=90.0)
    # The probe's own discovery may lag the live view's (a fresh clone's run: /slam/landmark_markers advertised
    # to the client, not yet known to the probe): wait until it knows every channel's topic too.
    graph.spin_until(lambda: set(channels) <= {topic for topic, _ in graph.node.get_topic_names_and_types()}, 30.0,
                     'the probe discovering every advertised topic')
    types = dict((topic, kinds[0]) for topic, kinds in graph.node.get_topic_names_and_types())
    for topic, channel in channels.items():
        assert channel['encoding'] == 'cdr' and channel['schemaEncoding'] == 'ros2msg', channel
        assert channel['schemaName'] == types[topic]
        assert channel['schema'] == message_definition(types[topic]), topic
    assert client.channels['/tf']['schemaName'] == 'foxglove.FrameTransforms'

    scans = raw_messages(graph, '/scan', LaserScan, qos_profile_sensor_data)
    paths = raw_messages(graph, '/foql/path', PathMsg, LATCHED)
    graph.spin_until(lambda: len(scans) >= 2 and paths, 30.0, 'the probe receiving /scan and /foql/path')
    client.subscribe('/scan', '/foql/path', '/tf', '/robot_description')

    # Byte for byte what the simulator published (the probe, subscribed first, saw the same samples).
    relayed = client.messages('/scan', 5, timeout=30.0)
    graph.spin_until(lambda: sum(m.payload in scans for m in relayed) >= 4, 5.0,
                     'the probe receiving the relayed scans (best effort: one may be lost)')
    decoded = [deserialize_message(m.payload, LaserScan) for m in relayed]
    assert all(scan.header.frame_id == 'laser' and len(scan.ranges) == 667 for scan in decoded)

    relayed_path = client.messages('/foql/path', 1, timeout=20.0)[0]   # latched: the plan in force
    graph.spin_until(lambda: relayed_path.payload in paths, 5.0, 'the probe receiving the relayed path')
    assert deserialize_message(relayed_path.payload, PathMsg).header.frame_id == 'map'

    description = client.messages('/robot_description', 1, timeout=20.0)[0]
    assert deserialize_message(description.payload, String).data == urdf_path().read_text()

    # The frames come as their sources do: map -> odom once the relay's reader of /slam/map_to_odom matched.
    seen, chain = {}, {('map', 'odom'), ('odom', 'base_link'), ('base_link', 'laser')}
    deadline = time.monotonic() + 30.0
    while not chain <= set(seen):
        assert time.monotonic() < deadline, f'frames after 30 s: {seen}'
        for parent, child, translation, rotation in frame_transforms(client.messages('/tf', 1)[0].payload):
            seen[(parent, child)] = translation
    assert seen[('base_link', 'laser')] == pytest.approx((0.0, 0.0, 0.57959))


@pytest.mark.slow
def test_a_client_that_stops_reading_does_not_delay_cmd_vel(live):
    """A client subscribed to everything stops reading for STALL_S: /cmd_vel keeps its rate and a second client
    its scans; the stalled client, once it reads again, gets the newest data (the oldest was dropped).

    Rates and gaps are per second of sim time (the /clock the probe last saw): a machine slowed by other
    load slows the simulator and the controller alike, which is no delay of /cmd_vel."""
    graph = live.graph
    sim = [0.0]
    commands = []
    graph.node.create_subscription(Clock, '/clock', lambda msg: sim.__setitem__(0, msg.clock.sec
                                                                              + msg.clock.nanosec * 1e-9), 10)
    graph.node.create_subscription(Twist, '/cmd_vel', lambda msg: commands.append(sim[0]), 10)
    blob_publisher = graph.node.create_publisher(String, '/bench/blob', 10)
    blob = String(data='x' * BLOB_BYTES)
    graph.node.create_timer(0.1, lambda: blob_publisher.publish(blob))
    reader = FoxgloveClient(live.url, timeout=20.0)
    staller = FoxgloveClient(live.url, timeout=20.0, receive_buffer=4096)
    for client in (reader, staller):
        client.wait_for_channels(GRAPH_TOPICS | {'/bench/blob'}, timeout=30.0)
    reader.subscribe('/scan', '/clock')
    staller.subscribe(*GRAPH_TOPICS, '/bench/blob')
    graph.spin_until(lambda: len(commands) >= 5, 20.0, '/cmd_vel flowing')

    def window(seconds, read_staller):
        """(/cmd_vel rate, its largest gap, the reader's /scan rate), per sim second, over seconds of wall time."""
        start_wall, start_sim, first, scans = time.monotonic(), sim[0], len(commands), 0
        while time.monotonic() - start_wall < seconds:
            graph.executor.spin_once(timeout_sec=0.01)
            while (message := reader.poll(0.0)) is not None:
                scans += message.topic == '/scan'
                if message.topic == '/clock':
                    reader.pending = reader.pending[-1:] + [message]
            while read_staller and staller.poll(0.0) is not None:
                staller.pending.clear()
        span = max(sim[0] - start_sim, 1e-9)
        stamps = commands[first:]
        gaps = [b - a for a, b in zip(stamps, stamps[1:])]
        return len(stamps) / span, max(gaps, default=span), scans / span

    window(3.0, read_staller=True)                               # the relay's subscriptions settle
    base_rate, base_gap, base_scans = window(4.0, read_staller=True)
    last_read = staller.messages('/clock', 1, timeout=20.0)[0]
    stall_rate, stall_gap, stall_scans = window(STALL_S, read_staller=False)
    print(f'/cmd_vel {base_rate:.1f} Hz (largest gap {base_gap * 1e3:.0f} ms) with both clients reading, '
          f'{stall_rate:.1f} Hz ({stall_gap * 1e3:.0f} ms) while one stopped; the other\'s /scan '
          f'{base_scans:.1f} -> {stall_scans:.1f} Hz (sim time)')
    # A /cmd_vel held up by the stalled client would stop for seconds; mission events (a plan) leave gaps
    # of a few hundred ms of sim time in either window.
    assert stall_rate >= 0.8 * base_rate, (stall_rate, base_rate)
    assert stall_gap < max(1.0, 2.0 * base_gap), (stall_gap, base_gap)
    assert stall_scans >= 0.7 * base_scans, (stall_scans, base_scans)

    # Reading again it catches up with the newest data: what could not be sent was dropped on the way (the
    # oldest first), so its /clock jumps forward; the reading client shows where "now" is.
    now = deserialize_message(reader.pending[-1].payload, Clock).clock.sec
    clocks = [deserialize_message(last_read.payload, Clock).clock]
    deadline = time.monotonic() + 30.0
    while clocks[-1].sec < now:
        assert time.monotonic() < deadline, f'the stalled client never caught up: {clocks[-1].sec} < {now}'
        clocks.append(deserialize_message(staller.messages('/clock', 1, timeout=20.0)[0].payload, Clock).clock)
    seconds = [c.sec + c.nanosec * 1e-9 for c in clocks]
    jump = max(b - a for a, b in zip(seconds, seconds[1:]))
    print(f'the stalled client caught up after {len(clocks)} /clock messages; its largest step {jump:.2f} s')
    assert jump > 1.0, f'no /clock message was dropped for the stalled client (largest step {jump:.3f} s)'
    staller.close()
    reader.close()


@pytest.mark.slow
def test_a_client_killed_mid_stream_leaves_the_others_served(live):
    first = FoxgloveClient(live.url, timeout=20.0)
    second = FoxgloveClient(live.url, timeout=20.0)
    for client in (first, second):
        client.wait_for_channels(['/scan', '/odom'], timeout=30.0)
        client.subscribe('/scan', '/odom')
        client.messages('/scan', 2, timeout=20.0)
    first.drop()                                                  # reset, no close handshake
    assert len(second.messages('/scan', 10, timeout=20.0)) == 10
    third = FoxgloveClient(live.url, timeout=20.0)
    third.wait_for_channels(GRAPH_TOPICS, timeout=30.0)
    third.subscribe('/odom', '/robot_description', '/foql/path')
    third.messages('/odom', 5, timeout=20.0)
    # Latched topics that the module's first client reads already: the newcomer gets their last message too.
    assert deserialize_message(third.messages('/robot_description', 1, timeout=20.0)[0].payload,
                               String).data == urdf_path().read_text()
    assert deserialize_message(third.messages('/foql/path', 1, timeout=20.0)[0].payload, PathMsg).header.frame_id \
        == 'map'
    second.close()
    third.close()
    assert live.bringup.running() and 'Traceback' not in live.node_log('live_view')


@pytest.mark.slow
def test_the_live_view_dying_leaves_the_mission_going(live):
    """Last in this module: the live view only watches, so its death is named and the robot goes on."""
    from mission_harness_pids import pid_of_module
    live.graph.spin_until(lambda: 'Foxglove WebSocket server on' in live.node_log('live_view'), 90.0,
                          'the live view serving')
    pid = pid_of_module(live.run_dir, 'nao_live_view.live_view_node')
    clock = live.graph.subscribe('/clock', Clock)
    live.graph.spin_until(lambda: clock, 20.0, '/clock')
    os.kill(pid, signal.SIGKILL)
    live.graph.spin_until(lambda: 'live_view died with exit code -9; it only watches' in live.bringup.log_tail(80),
                          20.0, 'bringup naming the dead live view')
    count = len(clock)
    live.graph.spin_until(lambda: len(clock) >= count + 50, 20.0, 'the graph going on')
    assert live.bringup.running(), live.bringup.log_tail(40)
