"""fastslam in a real rclpy graph: recorded /odom and /scan in, /slam/pose and the map out; faults; parameters.

The recording is made here with the simulator library (a drifting walk past the
paper scenario's obstacles); the node gets it message by message, each scan
only after the pose for the previous one came back, so nothing is dropped.
Scans are best effort: one is resent until its pose is back (a resent scan is
a duplicate and is dropped, which is what the node must do with one).
"""
import copy
import math
import signal
import subprocess
import sys

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseArray, PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import LandmarkArray
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import MarkerArray

from nao_foql_sim.scenario import load_scenario
from nao_foql_sim.simulation import SimConfig, Simulation

MODULE = 'nao_fastslam.fastslam_node'
WALK = [((0.1, 0.0, 0.0), 3.0), ((0.0, 0.06, 0.0), 5.0), ((0.1, 0.0, 0.0), 9.0)]
TURN = [((0.0, 0.0, 0.0), 0.5), ((0.0, 0.0, 0.5), 3.0)]  # from standing, in place at NAO's top rate: 0.05 rad a scan


def stamp_of(seconds):
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 10 ** 9, nanosec=nanoseconds % 10 ** 9)


def seconds_of(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def odom_message(state, t):
    msg = Odometry()
    msg.header.stamp = stamp_of(t)
    msg.header.frame_id = 'odom'
    msg.child_frame_id = 'base_link'
    msg.pose.pose.position.x, msg.pose.pose.position.y = state.x, state.y
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(state.yaw / 2), math.cos(state.yaw / 2)
    return msg


def scan_message(ranges, t, laser):
    msg = LaserScan()
    msg.header.stamp = stamp_of(t)
    msg.header.frame_id = 'laser'
    msg.angle_min, msg.angle_max, msg.angle_increment = laser.angle_min, laser.angle_max, laser.angle_increment
    msg.range_min, msg.range_max = laser.range_min, laser.range_max
    msg.ranges = ranges.astype(np.float32).tolist()
    return msg


def variant(scan, t=None, value=None, frame=None):
    """A copy of a scan restamped at t, with every range set to value, or in another frame."""
    msg = copy.deepcopy(scan)
    if t is not None:
        msg.header.stamp = stamp_of(t)
    if value is not None:
        msg.ranges = [value] * len(msg.ranges)
    if frame is not None:
        msg.header.frame_id = frame
    return msg


def record(walk, motion_noise_q):
    """(odom, scan, true pose, believed pose) per scan of a seeded walk in the paper scenario."""
    scenario = load_scenario('paper_two_obstacles')
    frames = []
    with Simulation(scenario, SimConfig(seed=5, motion_noise_q=motion_noise_q)) as sim:
        for command, duration in walk:
            end = sim.sim_time + duration
            while sim.sim_time < end - 1e-9:
                sim.set_command(*command)
                ranges = sim.step()
                if ranges is not None:
                    truth = sim.ground_truth()
                    frames.append((odom_message(sim.odometry(), sim.sim_time),
                                   scan_message(ranges, sim.sim_time, sim.config.laser),
                                   np.array([truth.x, truth.y, truth.yaw]), np.array(sim.odometry()[:3])))
    return frames


@pytest.fixture(scope='module')
def recording():
    """A drifting walk past the paper scenario's obstacles."""
    return record(WALK, 0.02)


@pytest.fixture(scope='module')
def turning():
    """A turn in place without motion noise: the odometry is the truth."""
    return record(TURN, 0.0)


class Feed:
    """The test's side of the graph: /odom and /scan publishers, /slam/pose received, the node's log."""

    def __init__(self, graph, *node_args):
        self.graph = graph
        self.process = graph.start_module('fastslam', MODULE, *node_args)
        self.odom = graph.node.create_publisher(Odometry, '/odom', 10)
        self.scans = graph.node.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
        self.poses = graph.subscribe('/slam/pose', PoseWithCovarianceStamped)
        graph.spin_until(lambda: self.odom.get_subscription_count() > 0 and self.scans.get_subscription_count() > 0,
                         30.0, 'fastslam subscribing')

    def log(self):
        return self.process.log_tail(100000)

    def wait_for_log(self, text, what=None):
        self.graph.spin_until(lambda: text in self.log(), 20.0, what or repr(text))

    def scan(self, msg, publisher=None):
        """Publish a scan (resent every 0.5 s) until the pose stamped like it is back; return that pose."""
        publisher = publisher or self.scans
        resend = self.graph.node.create_timer(0.5, lambda: publisher.publish(msg))
        publisher.publish(msg)
        self.graph.spin_until(lambda: any(p.header.stamp == msg.header.stamp for p in self.poses[-5:]), 20.0,
                              f'/slam/pose for the scan stamped {seconds_of(msg.header.stamp):.3f} s')
        self.graph.node.destroy_timer(resend)
        return next(p for p in reversed(self.poses) if p.header.stamp == msg.header.stamp)

    def frame(self, frame):
        """Send one recorded (odom, scan); return the position error of the pose that comes back [m]."""
        odom_msg, scan_msg, truth, _believed = frame
        self.odom.publish(odom_msg)
        position = self.scan(scan_msg).pose.pose.position
        return math.hypot(position.x - truth[0], position.y - truth[1])


def rmse(errors):
    return math.sqrt(np.mean(np.square(errors)))


def test_recorded_run_is_localised_better_than_dead_reckoning(ros_graph, recording):
    feed = Feed(ros_graph)
    landmarks = ros_graph.subscribe('/slam/landmarks', LandmarkArray)
    markers = ros_graph.subscribe('/slam/landmark_markers', MarkerArray)
    particles = ros_graph.subscribe('/slam/particles', PoseArray)
    corrections = ros_graph.subscribe('/slam/map_to_odom', PoseStamped)
    errors = [feed.frame(frame) for frame in recording]
    drift = [math.hypot(believed[0] - truth[0], believed[1] - truth[1]) for _, _, truth, believed in recording]
    print(f'fastslam node: pose RMSE {rmse(errors):.3f} m, dead reckoning {rmse(drift):.3f} m over {len(errors)} scans')
    assert rmse(errors) < 0.05
    assert rmse(errors) < rmse(drift)
    poses = feed.poses
    assert poses[-1].header.frame_id == 'map'
    assert len(poses[-1].pose.covariance) == 36 and poses[-1].pose.covariance[0] > 0.0
    ros_graph.spin_until(lambda: landmarks and landmarks[-1].header.stamp == poses[-1].header.stamp, 10.0,
                         'the last landmarks')
    mapped = landmarks[-1].landmarks
    scenario = load_scenario('paper_two_obstacles')
    truth_landmarks = [(o.x, o.y) for o in scenario.obstacles if o.landmark] + [(p.x, p.y) for p in scenario.landmarks]
    for lm in mapped:
        assert min(math.hypot(lm.position.x - x, lm.position.y - y) for x, y in truth_landmarks) < 0.1
    assert len(mapped) >= 2
    assert len(particles[-1].poses) == 100
    assert markers[-1].markers[0].action == 3  # DELETEALL, then the current landmarks
    assert corrections[-1].header.frame_id == 'map'
    assert 'dropped' not in feed.log() and 'resetting' not in feed.log()


def test_an_out_of_order_odom_is_dropped_not_a_reset(ros_graph, recording):
    """An /odom 20 ms older than the last one, from the start pose: used, it would pull the estimate back."""
    feed = Feed(ros_graph)
    errors = [feed.frame(frame) for frame in recording[:60]]
    late = copy.deepcopy(recording[0][0])
    late.header.stamp = stamp_of(seconds_of(recording[59][0].header.stamp) - 0.02)
    feed.odom.publish(late)
    feed.wait_for_log('/odom stamped 5.980000000 s, not after the last one used (6.000000000 s): out of order, '
                      'dropped')
    errors += [feed.frame(frame) for frame in recording[60:]]
    print(f'fastslam node, one /odom out of order: pose RMSE {rmse(errors):.3f} m, max {max(errors):.3f} m')
    assert rmse(errors) < 0.05 and max(errors[60:]) < 0.1
    assert 'resetting' not in feed.log()


def test_a_duplicate_scan_and_a_scan_in_another_frame_are_dropped(ros_graph, recording):
    feed = Feed(ros_graph)
    for frame in recording[:5]:
        feed.frame(frame)
    count = len(feed.poses)
    scan = recording[4][1]
    feed.scans.publish(scan)
    feed.wait_for_log('/scan stamped 0.500000000 s, not after the last one used (0.500000000 s): a duplicate, '
                      'dropped')
    feed.scans.publish(variant(recording[5][1], frame='odom'))
    feed.wait_for_log("/scan in frame 'odom', not 'laser': dropped")
    wrong_odom = copy.deepcopy(recording[5][0])
    wrong_odom.header.frame_id = 'map'
    feed.odom.publish(wrong_odom)
    feed.wait_for_log("/odom in frame 'map', not 'odom': dropped")
    assert len(feed.poses) == count, 'neither the duplicate nor the scan in frame odom gives a pose'
    for frame in recording[5:20]:
        assert feed.frame(frame) < 0.05
    assert 'resetting' not in feed.log()


def test_two_more_scan_publishers_with_interleaved_stamps_corrupt_nothing(ros_graph, recording):
    """Beside the real scans, one node sends all +inf just after each, another all 0.0 just before (too late)."""
    feed = Feed(ros_graph)
    rogues = {}
    for name in ('rogue_inf', 'rogue_zero'):
        rogue = rclpy.create_node(name, context=ros_graph.context)
        ros_graph.executor.add_node(rogue)
        rogues[name] = rogue.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
    ros_graph.spin_until(lambda: all(p.get_subscription_count() > 0 for p in rogues.values()), 30.0,
                         'fastslam subscribing to the rogue scans')
    errors, resend = [], None
    for frame in recording[:100]:
        errors.append(feed.frame(frame))  # its /odom also releases the +inf scan sent after the previous one
        if resend is not None:
            ros_graph.node.destroy_timer(resend)
        t = seconds_of(frame[1].header.stamp)
        rogues['rogue_zero'].publish(variant(frame[1], t=t - 0.05, value=0.0))  # older than the real one: dropped
        inf = variant(frame[1], t=t + 0.03, value=math.inf)  # used once the next /odom comes: no landmark in it
        resend = ros_graph.node.create_timer(0.5, lambda inf=inf: rogues['rogue_inf'].publish(inf))
        rogues['rogue_inf'].publish(inf)
    feed.wait_for_log('out of order, dropped')
    feed.wait_for_log('more than one publisher: /scan from /rogue_inf, /rogue_zero, /test_probe')
    inf_stamps = {(p.header.stamp.sec, p.header.stamp.nanosec) for p in feed.poses} & {
        (stamp_of(seconds_of(frame[1].header.stamp) + 0.03).sec, stamp_of(seconds_of(frame[1].header.stamp) + 0.03).nanosec)
        for frame in recording[:99]}
    print(f'fastslam node, two rogue /scan publishers: pose RMSE {rmse(errors):.3f} m, max {max(errors):.3f} m, '
          f'{len(inf_stamps)} of 99 +inf scans used')
    assert rmse(errors) < 0.05 and max(errors) < 0.1
    assert len(inf_stamps) >= 95, 'the +inf scans are used (best effort: a lost one may arrive too late)'
    assert 'resetting' not in feed.log()


def test_a_scan_that_arrives_before_its_odometry_waits_for_it(ros_graph, turning):
    """Turning at 0.5 rad/s, the scan placed at the /odom before it (0.1 s older) would be 0.05 rad off.

    The odometry heading the node paired with the scan is read back from what
    it publishes (map->odom correction = estimate * odom^-1), so the check does
    not depend on the filter's estimate, whose particles differ from run to
    run with the order in which the first messages arrive.
    """
    feed = Feed(ros_graph)
    corrections = ros_graph.subscribe('/slam/map_to_odom', PoseStamped)
    for frame in turning[:25]:
        feed.frame(frame)
    odom_msg, scan_msg, truth, _believed = turning[25]
    resend = ros_graph.node.create_timer(0.2, lambda: feed.scans.publish(scan_msg))
    feed.scans.publish(scan_msg)
    feed.wait_for_log('/scan stamped 2.600000000 s, not after the last one used (2.600000000 s): a duplicate, '
                      'dropped', 'the node holding the scan')
    ros_graph.node.destroy_timer(resend)
    assert all(p.header.stamp != scan_msg.header.stamp for p in feed.poses), 'no pose before its odometry'
    feed.odom.publish(odom_msg)
    ros_graph.spin_until(lambda: any(c.header.stamp == scan_msg.header.stamp for c in corrections), 20.0,
                         'the pose and correction once the odometry came')
    pose = next(p for p in feed.poses if p.header.stamp == scan_msg.header.stamp).pose.pose
    correction = next(c for c in corrections if c.header.stamp == scan_msg.header.stamp).pose
    paired_yaw = yaw_of(pose.orientation) - yaw_of(correction.orientation)
    error = math.remainder(paired_yaw - truth[2], math.tau)
    print(f'fastslam node, scan before its odometry: paired odometry heading error {error:+.4f} rad, estimate '
          f'{math.remainder(yaw_of(pose.orientation) - truth[2], math.tau):+.4f} rad')
    assert abs(error) < 0.01


def yaw_of(orientation):
    return 2.0 * math.atan2(orientation.z, orientation.w)


def test_a_clock_jump_back_resets_once_and_the_earlier_stamps_are_used(ros_graph, recording):
    feed = Feed(ros_graph, '--ros-args', '-p', 'use_sim_time:=true')
    clock = ros_graph.node.create_publisher(Clock, '/clock', 10)
    ros_graph.spin_until(lambda: clock.get_subscription_count() > 0, 30.0, 'fastslam subscribing to /clock')
    for frame in recording[:40]:
        clock.publish(Clock(clock=frame[0].header.stamp))
        feed.frame(frame)
    jump = Clock(clock=stamp_of(0.05))  # 3.95 s back: a simulator reset
    resend = ros_graph.node.create_timer(0.2, lambda: clock.publish(jump))
    clock.publish(jump)
    feed.wait_for_log('the clock jumped back by 3.950 s (more than reset_on_clock_jump_s): resetting FastSLAM to the '
                      'start pose')
    ros_graph.node.destroy_timer(resend)
    feed.scans.publish(recording[39][1])  # sent before the jump, arriving after it
    feed.wait_for_log('/scan stamped 4.000000000 s, 3.950 s ahead of the clock (0.050000000 s) since it jumped back: '
                      'sent before the jump, dropped')
    errors = []
    for frame in recording[:20]:
        clock.publish(Clock(clock=frame[0].header.stamp))
        errors.append(feed.frame(frame))
    assert max(errors) < 0.05, 'after the reset the walk starts again from the start pose'
    assert feed.log().count('resetting FastSLAM') == 1


def call(graph, service_type, name, **fields):
    return graph.call(service_type, f'/fastslam/{name}', service_type.Request(**fields))


def double(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))


def test_parameters_are_described_validated_and_applied_or_read_only(ros_graph, recording):
    feed = Feed(ros_graph)
    names = ['particles', 'association_gate', 'new_landmark_gate', 'q', 'scan_max_width_m', 'reset_on_clock_jump_s',
             'laser_frame']
    described = call(ros_graph, DescribeParameters, 'describe_parameters', names=names).descriptors
    assert all(d.description for d in described)
    by_name = {d.name: d for d in described}
    assert by_name['particles'].read_only and by_name['q'].read_only
    assert not by_name['association_gate'].read_only and not by_name['scan_max_width_m'].read_only
    assert by_name['particles'].integer_range[0].from_value == 1
    assert by_name['association_gate'].floating_point_range[0].to_value == 1000.0

    def set_(*parameters):
        return call(ros_graph, SetParameters, 'set_parameters', parameters=list(parameters)).results[0]

    def get(*wanted):
        values = call(ros_graph, GetParameters, 'get_parameters', names=list(wanted)).values
        return [v.double_value if v.type == ParameterType.PARAMETER_DOUBLE else v.integer_value for v in values]

    refused = set_(double('q', 0.05))
    assert not refused.successful and 'read-only' in refused.reason
    refused = set_(double('new_landmark_gate', 5.0))  # below association_gate (9.21)
    assert not refused.successful and 'new_landmark_gate' in refused.reason
    assert get('new_landmark_gate', 'q') == [18.42, 0.02], 'a refused value is never reported'
    refused = set_(double('scan_min_width_m', 0.5))  # above scan_max_width_m (0.4)
    assert not refused.successful and 'scan_min_width_m' in refused.reason
    accepted = set_(double('association_gate', 12.0))
    assert accepted.successful
    assert get('association_gate') == [12.0]
    feed.wait_for_log('parameters changed (association_gate)')
    for frame in recording[:10]:
        assert feed.frame(frame) < 0.05, 'the filter runs on with the wider gate'


@pytest.mark.parametrize('override, named', [('particles:=0', 'particles'),
                                             ('new_landmark_gate:=5.0', 'new_landmark_gate'),
                                             ('scan_min_width_m:=0.5', 'scan_min_width_m'),
                                             ('particles:=2.5', 'particles')])
def test_refuses_to_start_with_a_bad_parameter_naming_it(ros_graph, override, named):
    result = subprocess.run([sys.executable, '-m', MODULE, '--ros-args', '-p', override],
                            capture_output=True, text=True, timeout=60, env=ros_graph.env)
    assert result.returncode == 2 and named in result.stderr and 'Traceback' not in result.stderr


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_stops_cleanly_on_a_signal(ros_graph, recording, sig):
    feed = Feed(ros_graph)
    feed.frame(recording[0])
    feed.process.may_exit = True
    feed.process.popen.send_signal(sig)
    assert ros_graph.wait_for_exit(feed.process, 20.0) == 0
    assert 'Traceback' not in feed.log() and 'terminate called' not in feed.log()
