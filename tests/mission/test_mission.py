"""The whole mission through scripts/bringup.py, as a user runs it (paper Fig. 15).

Each run is a separate bringup process in the test's own ROS domain, headless,
at 2x real time. The test's probe node listens like a user's terminal would:
it subscribes to /foql/path only after the plan was made (a late subscriber).
"""
import json
import os
import signal
import sys
from pathlib import Path

import pytest
from nav_msgs.msg import Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

REPO = Path(__file__).resolve().parents[2]
BRINGUP = REPO / 'scripts' / 'bringup.py'
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
NODE_MODULES = ('nao_foql_sim.sim_node', 'nao_fastslam.fastslam_node', 'nao_foql_planner.obstacle_monitor_node',
                'nao_foql_planner.foql_planner_node', 'nao_fpi_controller.fpi_controller_node')


def start_bringup(graph, run_dir, *flags, timeout=240):
    process = graph.start('bringup', [sys.executable, str(BRINGUP), '--quiet', '--domain-id', str(graph.domain_id),
                                      '--real-time-factor', '2', '--run-dir', str(run_dir),
                                      '--timeout', str(timeout), *flags])
    process.may_exit = True
    return process


def node_processes(run_dir):
    """pid -> command line of the processes bringup started for this run (found by their ROS_LOG_DIR)."""
    marker = f'ROS_LOG_DIR={run_dir / "ros_log"}'.encode()
    found = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if marker in (entry / 'environ').read_bytes().split(b'\0'):
                found[int(entry.name)] = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode()
        except OSError:
            continue
    return {pid: cmd for pid, cmd in found.items() if any(module in cmd for module in NODE_MODULES)}


def summary_of(run_dir):
    return json.loads((run_dir / 'summary.json').read_text())


def assert_safe_arrival(summary):
    assert summary['reached_goal'], summary
    assert summary['collisions'] == 0
    assert summary['min_clearance_m'] >= 0.25
    assert summary['final_goal_error_m'] < 0.15


@pytest.mark.slow
@pytest.mark.parametrize('algorithm', ['traditional', 'optimized', 'foql'])
def test_paper_scenario_reaches_the_goal_with_each_learner(ros_graph, tmp_path, algorithm):
    record = tmp_path / 'run.mcap'
    flags = ['--until-goal', '--algorithm', algorithm, '--seed', '1']
    if algorithm == 'foql':
        flags += ['--record', str(record)]
    bringup = start_bringup(ros_graph, tmp_path, *flags)
    # Once bringup's progress line counts a plan, subscribe like a user's late `ros2 topic echo`.
    ros_graph.spin_until(lambda: 'plans=1' in bringup.log_tail(), 120.0, 'bringup reporting the first plan')
    late = ros_graph.wait_for_messages('/foql/path', PathMsg, qos=LATCHED, timeout=20.0)[0]
    assert late.header.frame_id == 'map' and len(late.poses) > 10
    assert ros_graph.wait_for_exit(bringup, 240.0) == 0, bringup.log_tail(40)
    summary = summary_of(tmp_path)
    assert_safe_arrival(summary)
    assert summary['foql_path_published']
    assert summary['alerts'] and summary['alerts'][0]['d_ro'] <= 0.35
    assert summary['plans'][0]['algorithm'] == algorithm and summary['plans'][0]['success']
    assert summary['slam_rmse_m'] < 0.06
    assert (tmp_path / 'report.png').stat().st_size > 10_000
    if algorithm == 'foql':
        assert_recording_holds(record, ['/scan', '/odom', '/foql/path', '/cmd_vel'])


def assert_recording_holds(path, topics):
    """Read the MCAP back with rosbags (not the writer) and check the topics and a path message."""
    from rosbags.highlevel import AnyReader
    with AnyReader([path]) as reader:
        counts = {connection.topic: connection.msgcount for connection in reader.connections}
        for topic in topics:
            assert counts.get(topic, 0) > 0, f'{topic} missing from the recording: {counts}'
        paths = [c for c in reader.connections if c.topic == '/foql/path']
        messages = [reader.deserialize(raw, paths[0].msgtype) for _, _, raw in reader.messages(connections=paths)]
        assert all(message.header.frame_id == 'map' for message in messages)
        assert len(messages[0].poses) == 0  # accepting the goal: no avoidance path yet, the straight line
        assert any(len(message.poses) > 1 for message in messages)


@pytest.mark.slow
@pytest.mark.parametrize('scenario', ['narrow_passage', 'cluttered_room'])
def test_other_scenarios_reach_their_goals(ros_graph, tmp_path, scenario):
    bringup = start_bringup(ros_graph, tmp_path, '--until-goal', '--scenario', scenario, '--seed', '2')
    assert ros_graph.wait_for_exit(bringup, 300.0) == 0, bringup.log_tail(40)
    summary = summary_of(tmp_path)
    assert summary['reached_goal'], summary
    assert summary['collisions'] == 0


@pytest.mark.slow
def test_ctrl_c_leaves_no_process_behind(ros_graph, tmp_path):
    bringup = start_bringup(ros_graph, tmp_path)
    ros_graph.spin_until(lambda: 'plans=1' in bringup.log_tail(), 120.0, 'the robot walking and a plan made')
    assert len(node_processes(tmp_path)) == len(NODE_MODULES)
    os.kill(bringup.pid, signal.SIGINT)
    assert ros_graph.wait_for_exit(bringup, 60.0) == 0
    assert node_processes(tmp_path) == {}
    assert 'stopped by SIGINT' in bringup.log_tail()


@pytest.mark.slow
def test_a_dying_node_stops_the_robot_and_bringup_names_it(ros_graph, tmp_path):
    from geometry_msgs.msg import Twist
    bringup = start_bringup(ros_graph, tmp_path)
    commands = ros_graph.subscribe('/cmd_vel', Twist)
    ros_graph.spin_until(lambda: any(c.linear.x > 0.01 for c in commands), 120.0, 'the robot walking')
    fastslam = [pid for pid, cmd in node_processes(tmp_path).items() if 'nao_fastslam' in cmd]
    assert len(fastslam) == 1
    os.kill(fastslam[0], signal.SIGKILL)
    assert ros_graph.wait_for_exit(bringup, 60.0) != 0
    log = bringup.log_tail(60)
    assert 'node fastslam died' in log and 'robot stopped' in log
    assert commands[-1].linear.x == 0.0 and commands[-1].linear.y == 0.0 and commands[-1].angular.z == 0.0
    assert node_processes(tmp_path) == {}
