"""The whole mission through scripts/bringup.py, as a user runs it (paper Fig. 15).

Each run is a separate bringup process in the test's own ROS domain, headless,
as fast as the graph allows (lockstep). The test's probe node listens like a user's terminal would:
it subscribes to /foql/path only after the plan was made (a late subscriber).
"""
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from nav_msgs.msg import Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

REPO = Path(__file__).resolve().parents[2]
BRINGUP = REPO / 'scripts' / 'bringup.py'
POSE_TIMEOUT_S = 0.5   # fpi_controller.yaml: pose_timeout, after which the controller commands zero
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def start_bringup(graph, run_dir, *flags, timeout=240):
    process = graph.start('bringup', [sys.executable, str(BRINGUP), '--quiet', '--domain-id', str(graph.domain_id),
                                      '--real-time-factor', '0', '--run-dir', str(run_dir),
                                      '--timeout', str(timeout), *flags])
    process.may_exit = True
    return process


def summary_of(run_dir):
    return json.loads((run_dir / 'summary.json').read_text())


def assert_safe_arrival(summary):
    assert summary['reached_goal'], summary
    assert summary['collisions'] == 0
    assert summary['min_clearance_m'] >= 0.25
    assert summary['final_goal_error_m'] < 0.15


@pytest.mark.slow
@pytest.mark.parametrize('algorithm', [pytest.param('traditional', marks=pytest.mark.missions),
                                       pytest.param('optimized', marks=pytest.mark.missions), 'foql'])
def test_paper_scenario_reaches_the_goal_with_each_learner(ros_graph, tmp_path, algorithm):
    record = tmp_path / 'run.mcap'
    flags = ['--until-goal', '--algorithm', algorithm, '--seed', '1']
    if algorithm == 'foql':
        flags += ['--record', str(record)]
    bringup = start_bringup(ros_graph, tmp_path, *flags)
    # Once bringup's progress line counts a plan, subscribe like a user's late `ros2 topic echo`. A line comes
    # every 2 s of wall time, so the count it shows may already be 2 (a replan), never only 1 (seen in CI).
    ros_graph.spin_until(lambda: re.search(r'plans=[1-9]', bringup.log_tail()), 120.0,
                         'bringup reporting a plan')
    late = ros_graph.wait_for_messages('/foql/path', PathMsg, qos=LATCHED, timeout=20.0)[0]
    late_raw = ros_graph.wait_for_messages('/foql/path_raw', PathMsg, qos=LATCHED, timeout=20.0)[0]
    assert late.header.frame_id == late_raw.header.frame_id == 'map' and late.header.stamp == late_raw.header.stamp
    assert len(late_raw.poses) > 10 and 2 <= len(late.poses) < len(late_raw.poses)  # cells, and smoothed
    assert ros_graph.wait_for_exit(bringup, 240.0) == 0, bringup.log_tail(40)
    summary = summary_of(tmp_path)
    assert_safe_arrival(summary)
    assert summary['foql_path_published']
    assert summary['alerts'] and summary['alerts'][0]['d_ro'] <= 0.35
    assert summary['plans'][0]['algorithm'] == algorithm and summary['plans'][0]['success']
    assert summary['slam_rmse_m'] < 0.06
    assert (tmp_path / 'report.png').stat().st_size > 10_000
    if algorithm == 'foql':
        assert_recording_holds(record, ['/scan', '/odom', '/foql/path', '/foql/path_raw', '/cmd_vel'])
        assert_no_stop_while_avoiding(record)


def assert_recording_holds(path, topics):
    """Read the MCAP back with rosbags (not the writer) and check the topics and a path message."""
    from rosbags.highlevel import AnyReader
    with AnyReader([path]) as reader:
        counts = {connection.topic: connection.msgcount for connection in reader.connections}
        assert counts.get('/tf', 0) > 0 and counts.get('/tf_static') == 1 and counts.get('/robot_description') == 1
        for topic in topics:
            assert counts.get(topic, 0) > 0, f'{topic} missing from the recording: {counts}'
        paths = [c for c in reader.connections if c.topic == '/foql/path']
        messages = [reader.deserialize(raw, paths[0].msgtype) for _, _, raw in reader.messages(connections=paths)]
        assert all(message.header.frame_id == 'map' for message in messages)
        assert len(messages[0].poses) == 0  # accepting the goal: no avoidance path yet, the straight line
        assert any(len(message.poses) > 1 for message in messages)


def assert_no_stop_while_avoiding(path):
    """From the controller's first command on the avoidance path to the goal the true pose never stands still
    (the paper's tracker stopped at the checkerboard's corners): every footstep (0.5 s of sim time) moves the
    robot at least 1 cm or turns it at least 0.05 rad, but the first second and the last (it slows onto the
    goal). At a tight corner it slows to about 0.036 m/s while it turns (1.8 cm in a footstep, seen once);
    turning toward the path it moved 8 mm in a footstep once (CI); standing moves and turns it 0.

    The first command (its /fpi/error), not the path's stamp (its alert's): the robot stands until the plan
    arrives, and in a fresh clone's run the first alert reached the planner 1.0 s (wall) late, before DDS had
    matched the monitor's publisher with the planner: 4 s of standing at real-time factor 0.

    Footsteps in which the controller did not track for longer than its pose_timeout (0.5 s without a
    /fpi/error) are left out: it stood for a late pose or an unchecked scan, which the controller's node tests
    cover, not at a corner. On a loaded CI machine the monitor fell behind once and the robot stood 1.8 s
    (sim) with no /fpi/error; at most a fifth of the footsteps may be left out, so the check cannot vanish."""
    from rosbags.highlevel import AnyReader
    with AnyReader([path]) as reader:
        wanted = [c for c in reader.connections if c.topic in ('/foql/path', '/sim/ground_truth', '/fpi/error')]
        truth, path_at, tracking = [], None, []
        for connection, _, raw in reader.messages(connections=wanted):
            message = reader.deserialize(raw, connection.msgtype)
            t = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
            if connection.topic == '/foql/path' and len(message.poses) and path_at is None:
                path_at = t
            elif connection.topic == '/fpi/error':
                tracking.append(t)
            elif connection.topic == '/sim/ground_truth':
                q = message.pose.pose.orientation
                yaw = np.arctan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
                truth.append((t, message.pose.pose.position.x, message.pose.pose.position.y, yaw))
    truth = np.array(truth)
    assert path_at is not None
    following = min(t for t in tracking if t >= path_at)
    assert following - path_at < 5.0, f'the plan came {following - path_at:.1f} s after its alert'
    goal = np.array([2.0, 0.0])
    arrived = truth[np.flatnonzero(np.hypot(*(truth[:, 1:3] - goal).T) < 0.15)[0], 0]
    samples = np.arange(following + 1.0, arrived - 1.0, 0.5)
    poses = truth[np.searchsorted(truth[:, 0], samples), 1:]
    steps = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    turns = np.abs(np.angle(np.exp(1j * np.diff(poses[:, 2]))))
    stood = (steps < 0.01) & (turns < 0.05)
    tracked = np.array(sorted(tracking))
    gaps = np.flatnonzero(np.diff(tracked) > POSE_TIMEOUT_S)
    held = np.zeros(len(steps), bool)
    for gap in gaps:   # footsteps [samples[k], samples[k + 1]] that overlap a stretch without tracking
        held |= (samples[:-1] < tracked[gap + 1]) & (samples[1:] > tracked[gap])
    assert held.sum() <= len(held) / 5, f'the controller did not track in {held.sum()} of {len(held)} footsteps'
    stood &= ~held
    assert not stood.any(), (f'the robot stood still while avoiding, at {samples[1:][stood].round(1).tolist()} s: '
                             f'steps {np.round(steps, 3).tolist()}, turns {np.round(turns, 3).tolist()}')


@pytest.mark.missions  # long_course was in make test (24-40 s); the mission bench walks every one 60 times
@pytest.mark.parametrize('scenario', ['long_course', 'narrow_passage', 'cluttered_room', 'facing_away', 'wall_gap',
                                      'low_obstacles'])
def test_other_scenarios_reach_their_goals(ros_graph, tmp_path, scenario):
    bringup = start_bringup(ros_graph, tmp_path, '--until-goal', '--scenario', scenario, '--seed', '2')
    assert ros_graph.wait_for_exit(bringup, 300.0) == 0, bringup.log_tail(40)
    summary = summary_of(tmp_path)
    assert_safe_arrival(summary)


@pytest.mark.slow
def test_an_enclosed_goal_ends_as_unreachable_within_the_budget(ros_graph, tmp_path):
    bringup = start_bringup(ros_graph, tmp_path, '--until-goal', '--scenario', 'enclosed_goal', '--seed', '2')
    assert ros_graph.wait_for_exit(bringup, 300.0) == 3, bringup.log_tail(40)
    assert 'bringup: goal unreachable: ' in bringup.log_tail(5)
    summary = summary_of(tmp_path)
    assert summary['unreachable_reason'] and not summary['reached_goal']
    assert summary['collisions'] == 0
    # The budgets: 3 s blocked, or 40 s of walking without progress, after the walk there (about 25 s). The
    # end may come before any alert: the local map sees the walls round the goal from afar.
    assert summary['sim_time_s'] - summary['goal_accepted_s'] <= 70.0, summary


@pytest.mark.slow
@pytest.mark.parametrize('scenario', ['person_crossing'] + [pytest.param(name, marks=pytest.mark.missions) for name in (
    'oncoming', 'patrol', 'paper_with_walker')])
def test_moving_obstacles_are_let_pass_and_never_walked_into(ros_graph, tmp_path, scenario):
    """Issue 12: the robot stands for a body crossing its way (a yield, in the monitor's log), walks on, and
    never moves into it; a body that walks into a robot that stood is counted apart (collisions_hit_standing)."""
    bringup = start_bringup(ros_graph, tmp_path, '--until-goal', '--scenario', scenario, '--seed', '2')
    assert ros_graph.wait_for_exit(bringup, 300.0) in (0, 5), bringup.log_tail(40)   # 5: reached, with collisions
    summary = summary_of(tmp_path)
    assert summary['reached_goal'] and summary['final_goal_error_m'] < 0.15, summary
    # No contact of the robot's own: none in the 160 bench runs at fac47de and 3e63e53 and the 60 paper_with_walker
    # runs recorded at 78d3eff and 3e63e53 (README, "Moving obstacles"); patrol and paper_with_walker had them in
    # 1-4 of 20 runs before f3b2ebd, paper_with_walker in 1 of 20 at bf10dfa.
    assert summary['collisions'] == 0, summary
    monitor_log = (tmp_path / 'obstacle_monitor.log').read_text()
    assert 'yielding: ' in monitor_log and 'walking on' in monitor_log
    if scenario == 'person_crossing':      # the benches: at least 0.387 m (0.211 m the table before) in 20 of 20
        assert summary['min_clearance_moving_m'] >= 0.15, summary
