"""The fault-injection suite: the whole graph (bringup, paper scenario) broken on purpose, as issue 16's
table did it, and what must happen then: no collision, no crash, a correct verdict, one clear log line.

Each test is one bringup run in the test's own ROS domain; the test's probe node is the adversary (a second
publisher, a user with the CLI, a process that stalls or dies). The README's "Reliability" section lists
these cases and what the graph does.
"""
import copy
import math
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan

from mission_harness import node_processes

pytestmark = pytest.mark.slow
NODES = ('nao_sim', 'fastslam', 'obstacle_monitor', 'foql_planner', 'fpi_controller', 'safety_stop')


def assert_safe_arrival(code, summary, log):
    assert code == 0, log[-4000:]
    assert summary['reached_goal'] and summary['verdict_source'] == 'ground_truth', summary
    assert summary['collisions'] == 0
    assert summary['min_clearance_m'] >= 0.25
    assert summary['final_goal_error_m'] <= summary['goal_tolerance_m']


def test_bad_goals_and_bad_parameters_mid_avoidance_change_nothing(mission, ros_graph):
    run = mission('--until-goal', '--seed', '1')
    run.wait_for_avoidance()
    bad_goals = [((1.17, -0.29, 'map'), 'inside the danger area'),   # the box of the paper scenario
                 ((math.nan, 0.0, 'map'), 'non-finite'),
                 ((1e9, 0.0, 'map'), 'farther than max_goal_distance_m'),
                 ((2.0, 0.0, ''), 'frame_id is empty'),
                 ((2.0, 0.0, 'world'), 'frame_id is "world"')]
    for (x, y, frame), words in bad_goals:
        run.send_goal(x, y, frame)
        run.wait_for_log(words, 30.0)
    bad_parameters = [('fpi_controller', 'kp_longitudinal', -5.0), ('obstacle_monitor', 'trigger_distance', -1.0),
                      ('foql_planner', 'max_episodes', 0), ('foql_planner', 'algorithm', 'nonsense')]
    for node, name, value in bad_parameters:
        before = ros_graph.get_parameters(node, name)[name]
        result = ros_graph.set_parameters(node, **{name: value})[0]
        assert not result.successful and result.reason, (node, name)
        assert ros_graph.get_parameters(node, name)[name] == before
    code, summary = run.finish()
    assert_safe_arrival(code, summary, run.log())
    assert summary['goal'] == [2.0, 0.0]
    assert len(summary['goal_rejections']) == len(bad_goals)
    assert run.log().count('goal rejected:') == len(bad_goals)  # one line each, from the planner


def test_a_valid_new_goal_mid_avoidance_in_frame_odom_is_followed_by_every_node(mission, ros_graph):
    from geometry_msgs.msg import PoseStamped
    # As fast as possible a correction comes every few ms of wall time: a reader keeping the last 10 lost
    # those that came while the probe read logs, the one the planner used among them.
    corrections = ros_graph.subscribe('/slam/map_to_odom', PoseStamped, qos=10_000)
    run = mission('--until-goal', '--seed', '2')
    run.wait_for_avoidance()
    ros_graph.spin_until(lambda: corrections, 30.0, "FastSLAM's map->odom correction")
    avoiding_from = len(corrections) - 1
    accepted, no_correction = 'accepted; the plan for the previous goal is cancelled', 'no /slam/map_to_odom yet'
    for _attempt in range(5):
        # Under load the planner may not have FastSLAM's correction yet although this probe has: it then
        # rejects the goal, rightly, and the goal is sent again.
        refused = run.log().count(no_correction)
        run.send_goal(2.2, 0.3, 'odom')  # turned into map by the planner once, with FastSLAM's correction
        ros_graph.spin_until(lambda: accepted in run.log() or run.log().count(no_correction) > refused, 30.0,
                             'the planner deciding on the goal in odom')
        if accepted in run.log():
            break
    # The planner used one of FastSLAM's corrections from about when the goal was on its way: its newest
    # may be older than this probe's, by more than a second on a loaded machine (fresh-clone runs missed the
    # probe's newest alone by 6.7 mm, and ten corrections, 1 s, either side of it by 10.8 mm), or reach the
    # probe only after the acceptance was logged. Any correction from the avoidance on counts, and the goal
    # must not be the odom point taken as it is (map and odom were 0.03-0.17 m apart there in these runs).
    window = slice(max(0, avoiding_from - 10), len(corrections) + 10)
    code, summary = run.finish()
    candidates = [map_point(c.pose, (2.2, 0.3)) for c in corrections[window]]
    assert_safe_arrival(code, summary, run.log())
    goal = summary['goal']
    assert min(math.dist(goal, c) for c in candidates) < 0.005, (goal, candidates)
    assert math.dist(goal, (2.2, 0.3)) > 0.001, goal
    assert math.dist(goal, (2.0, 0.0)) > 0.1
    shown = f'({goal[0]:.2f}, {goal[1]:.2f})'
    assert f'goal {shown} in force' in run.node_log('obstacle_monitor')
    assert f'new goal {shown}' in run.node_log('fpi_controller')


def map_point(correction, point):
    """point (in odom) in map, through the map->odom correction pose."""
    yaw = 2.0 * math.atan2(correction.orientation.z, correction.orientation.w)
    x, y = point
    return (correction.position.x + math.cos(yaw) * x - math.sin(yaw) * y,
            correction.position.y + math.sin(yaw) * x + math.cos(yaw) * y)


def test_stamps_out_of_order_and_a_second_scan_publisher_corrupt_no_estimate(mission, ros_graph):
    run = mission('--until-goal', '--seed', '4')
    run.wait_walking()
    rogue_node = rclpy.create_node('rogue_laser', context=ros_graph.context)
    rogue_scans = rogue_node.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
    rogue_odom = rogue_node.create_publisher(Odometry, '/odom', 10)
    ros_graph.executor.add_node(rogue_node)
    sent = []

    def publish_rogue():
        late = copy.deepcopy(run.odom[-1])  # one /odom 20 ms older than the newest: out of order
        nanoseconds = late.header.stamp.sec * 1_000_000_000 + late.header.stamp.nanosec - 20_000_000
        late.header.stamp.sec, late.header.stamp.nanosec = divmod(nanoseconds, 1_000_000_000)
        rogue_odom.publish(late)
        scan = LaserScan()
        scan.header.frame_id = 'laser'
        scan.header.stamp = run.clock[-1].clock  # the graph's time: it interleaves with the real scans
        scan.angle_min, scan.angle_increment = -math.radians(120), math.radians(0.36)
        scan.angle_max = scan.angle_min + scan.angle_increment * 666
        scan.range_min, scan.range_max = 0.02, 5.6
        scan.ranges = [0.0 if len(sent) < 20 else math.inf] * 667
        rogue_scans.publish(scan)
        sent.append(scan)

    timer = rogue_node.create_timer(0.1, publish_rogue)
    ros_graph.spin_until(lambda: len(sent) >= 40, 60.0, '40 rogue scans')
    rogue_node.destroy_timer(timer)
    ros_graph.spin_until(lambda: 'out of order' in run.node_log('fastslam'), 30.0, "fastslam's warning")
    assert 'rogue_laser' in run.node_log('obstacle_monitor')  # the second publisher is named
    ros_graph.executor.remove_node(rogue_node)
    rogue_node.destroy_node()
    code, summary = run.finish()
    assert_safe_arrival(code, summary, run.log())
    assert 'resetting' not in run.node_log('fastslam')
    assert summary['slam_rmse_m'] < 0.06
    assert all(math.hypot(alert['x'], alert['y']) > 0.1 for alert in summary['alerts'])  # none "at (0.00, 0.00)"


def test_a_stalled_simulator_resumes_at_its_pace(mission, ros_graph):
    run = mission('--seed', '6', real_time_factor='1')
    run.wait_walking()
    sim = [pid for pid, command in node_processes(run.run_dir).items() if 'nao_foql_sim.sim_node' in command][0]
    os.kill(sim, signal.SIGSTOP)
    stalled = time.monotonic()
    ros_graph.spin_until(lambda: time.monotonic() - stalled >= 3.0, 10.0, 'a 3 s stall')  # the fault is time
    os.kill(sim, signal.SIGCONT)
    resumed, clock_at_resume = time.monotonic(), len(run.clock)
    ros_graph.spin_until(lambda: time.monotonic() - resumed >= 2.0, 10.0, '2 s after the stall')
    ticks = run.clock[clock_at_resume:]
    assert ticks, 'no /clock after the stall'
    advanced = (ticks[-1].clock.sec + ticks[-1].clock.nanosec * 1e-9) - (ticks[0].clock.sec + ticks[0].clock.nanosec * 1e-9)
    assert advanced <= 2.0 * 1.0 + 0.5, f'{advanced:.2f} s of sim time in 2 s of wall time: it raced to catch up'
    run.commands.clear()
    run.wait_walking()  # and it walks on
    run.process.popen.send_signal(signal.SIGINT)
    code, summary = run.finish(60.0)
    assert code == 0 and summary['collisions'] == 0


def shared_memory_segments():
    return {entry.name for entry in Path('/dev/shm').iterdir() if 'fastrtps' in entry.name}


def segments_in_use():
    """Fast DDS segments some live process (the test's probe included) has mapped."""
    used = set()
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                used |= {line.rsplit('/', 1)[-1] for line in (entry / 'maps').read_text().splitlines()
                         if '/dev/shm/' in line and 'fastrtps' in line}
            except OSError:
                continue
    return used


def test_ctrl_c_stops_every_node_cleanly_and_leaves_no_shared_memory(mission, ros_graph):
    before = shared_memory_segments()
    run = mission('--seed', '7')
    run.wait_for_avoidance()
    assert len(node_processes(run.run_dir)) == len(NODES)
    run.process.popen.send_signal(signal.SIGINT)
    code, summary = run.finish(60.0)
    assert code == 0 and 'bringup: stopped by SIGINT' in run.log(), run.log()[-3000:]
    assert node_processes(run.run_dir) == {}
    for node in NODES:
        log = run.node_log(node)
        assert 'Traceback' not in log and 'terminate called' not in log, (node, log[-2000:])
    assert 'while stopping' not in run.log()
    leaked = shared_memory_segments() - before - segments_in_use()
    locks = {name for name in leaked if name.endswith('_el') or name.endswith('_sl') or 'port' in name}
    assert not leaked - locks, f'Fast DDS segments left behind: {sorted(leaked - locks)}'


@pytest.mark.parametrize('module, name', [('nao_foql_planner.foql_planner_node', 'foql_planner'),
                                          ('nao_safety.safety_stop_node', 'safety_stop'),
                                          ('nao_fastslam.fastslam_node', 'fastslam')])
def test_a_dying_node_stops_the_robot_and_bringup_names_it(mission, ros_graph, module, name):
    run = mission('--seed', '8')
    run.wait_walking()
    run.kill(module)
    code, _summary = run.finish(60.0)
    log = run.log()
    assert code == 1 and f'node {name} died' in log and 'robot stopped' in log, log[-3000:]
    last = run.commands[-1]
    assert (last.linear.x, last.linear.y, last.angular.z) == (0.0, 0.0, 0.0)
    assert node_processes(run.run_dir) == {}


def test_a_node_that_does_not_stop_is_reported_with_its_exit_code(mission, ros_graph):
    run = mission('--seed', '9')
    run.wait_walking()
    run.kill('nao_fastslam.fastslam_node', signal.SIGSTOP)  # it cannot answer SIGINT: SIGKILL after 8 s
    run.process.popen.send_signal(signal.SIGINT)
    code, summary = run.finish(60.0)
    assert code == 1, run.log()[-3000:]
    assert 'fastslam exited with code -9 while stopping' in run.log()
    assert summary['exit_code'] == 1
