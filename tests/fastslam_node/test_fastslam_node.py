"""fastslam in a real rclpy graph: recorded /odom and /scan in, /slam/pose and the map out.

The recording is made here with the simulator library (a drifting walk past the
paper scenario's obstacles); the node gets it message by message, each scan
only after the pose for the previous one came back, so nothing is dropped.
"""
import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseArray, PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import LandmarkArray
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import MarkerArray

from nao_foql_sim.scenario import load_scenario
from nao_foql_sim.simulation import SimConfig, Simulation

MODULE = 'nao_fastslam.fastslam_node'
WALK = [((0.1, 0.0, 0.0), 3.0), ((0.0, 0.06, 0.0), 5.0), ((0.1, 0.0, 0.0), 9.0)]


def stamp_of(seconds):
    from builtin_interfaces.msg import Time
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 10 ** 9, nanosec=nanoseconds % 10 ** 9)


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


@pytest.fixture(scope='module')
def recording():
    """(odom, scan, true pose) per scan of a seeded drifting walk in the paper scenario."""
    scenario = load_scenario('paper_two_obstacles')
    frames = []
    with Simulation(scenario, SimConfig(seed=5, motion_noise_q=0.02)) as sim:
        for command, duration in WALK:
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


def test_recorded_run_is_localised_better_than_dead_reckoning(ros_graph, recording):
    ros_graph.start_module('fastslam', MODULE)
    odom = ros_graph.node.create_publisher(Odometry, '/odom', 10)
    scans = ros_graph.node.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
    poses = ros_graph.subscribe('/slam/pose', PoseWithCovarianceStamped)
    landmarks = ros_graph.subscribe('/slam/landmarks', LandmarkArray)
    markers = ros_graph.subscribe('/slam/landmark_markers', MarkerArray)
    particles = ros_graph.subscribe('/slam/particles', PoseArray)
    corrections = ros_graph.subscribe('/slam/map_to_odom', PoseStamped)
    ros_graph.spin_until(lambda: odom.get_subscription_count() > 0 and scans.get_subscription_count() > 0,
                         30.0, 'fastslam subscribing')
    errors, drift = [], []
    for index, (odom_msg, scan_msg, truth, believed) in enumerate(recording):
        odom.publish(odom_msg)
        # Resend until the pose for this scan is back (best-effort scans may be lost before matching).
        resend = ros_graph.node.create_timer(0.5, lambda m=scan_msg: scans.publish(m))
        scans.publish(scan_msg)
        ros_graph.spin_until(lambda: poses and poses[-1].header.stamp == scan_msg.header.stamp, 20.0,
                             f'/slam/pose for scan {index}')
        ros_graph.node.destroy_timer(resend)
        estimate = poses[-1].pose.pose.position
        errors.append(math.hypot(estimate.x - truth[0], estimate.y - truth[1]))
        drift.append(math.hypot(believed[0] - truth[0], believed[1] - truth[1]))
    rmse = math.sqrt(np.mean(np.square(errors)))
    dead_reckoning = math.sqrt(np.mean(np.square(drift)))
    print(f'fastslam node: pose RMSE {rmse:.3f} m, dead reckoning {dead_reckoning:.3f} m over {len(errors)} scans')
    assert rmse < 0.05
    assert rmse < dead_reckoning
    assert poses[-1].header.frame_id == 'map'
    assert len(poses[-1].pose.covariance) == 36 and poses[-1].pose.covariance[0] > 0.0
    mapped = landmarks[-1].landmarks
    scenario = load_scenario('paper_two_obstacles')
    truth_landmarks = [(o.x, o.y) for o in scenario.obstacles if o.landmark] + [(p.x, p.y) for p in scenario.landmarks]
    for lm in mapped:
        assert min(math.hypot(lm.position.x - x, lm.position.y - y) for x, y in truth_landmarks) < 0.1
    assert len(mapped) >= 2
    assert len(particles[-1].poses) == 100
    assert markers[-1].markers[0].action == 3  # DELETEALL, then the current landmarks
    assert corrections[-1].header.frame_id == 'map'


def test_time_going_backwards_resets_the_filter(ros_graph, recording):
    process = ros_graph.start_module('fastslam', MODULE)
    odom = ros_graph.node.create_publisher(Odometry, '/odom', 10)
    scans = ros_graph.node.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
    poses = ros_graph.subscribe('/slam/pose', PoseWithCovarianceStamped)
    ros_graph.spin_until(lambda: scans.get_subscription_count() > 0, 30.0, 'fastslam subscribing')
    for odom_msg, scan_msg, _truth, _believed in (recording[20], recording[0]):
        odom.publish(odom_msg)
        resend = ros_graph.node.create_timer(0.5, lambda m=scan_msg: scans.publish(m))
        scans.publish(scan_msg)
        ros_graph.spin_until(lambda: poses and poses[-1].header.stamp == scan_msg.header.stamp, 20.0, '/slam/pose')
        ros_graph.node.destroy_timer(resend)
    ros_graph.spin_until(lambda: 'resetting FastSLAM' in process.log_tail(), 10.0, 'the reset warning')


def test_refuses_to_start_with_no_particles(ros_graph):
    import subprocess
    import sys
    result = subprocess.run([sys.executable, '-m', MODULE, '--ros-args', '-p', 'particles:=0'],
                            capture_output=True, text=True, timeout=60, env=ros_graph.env)
    assert result.returncode == 2 and 'particles' in result.stderr
