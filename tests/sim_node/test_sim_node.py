"""nao_sim in a real rclpy graph on sim time: topics, frames, the laser, /cmd_vel, the watchdog."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from nao_foql_msgs.msg import SimStatus
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan

from nao_foql_sim.robot_model import JOINT_NAMES
from nao_foql_sim.scenario import load_scenario

MODULE = 'nao_foql_sim.sim_node'


def start_sim(graph, *params):
    args = ['--ros-args', '-p', 'real_time_factor:=4.0', '-p', 'seed:=3']
    for param in params:
        args += ['-p', param]
    return graph.start_module('nao_sim', MODULE, *args)


def seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def test_publishes_every_topic_with_the_right_frames(ros_graph):
    start_sim(ros_graph)
    scan = ros_graph.wait_for_messages('/scan', LaserScan, qos=qos_profile_sensor_data, timeout=30.0)[0]
    odom = ros_graph.wait_for_messages('/odom', Odometry)[0]
    truth = ros_graph.wait_for_messages('/sim/ground_truth', Odometry)[0]
    joints = ros_graph.wait_for_messages('/joint_states', JointState)[0]
    clocks = ros_graph.wait_for_messages('/clock', Clock, count=20)
    status = ros_graph.wait_for_messages('/sim/status', SimStatus)[0]
    assert scan.header.frame_id == 'laser'
    assert len(scan.ranges) == 667
    assert scan.angle_min == pytest.approx(-math.radians(120), abs=scan.angle_increment)
    assert scan.angle_max == pytest.approx(-scan.angle_min, abs=1e-6)
    assert scan.angle_increment == pytest.approx(math.radians(0.36), rel=1e-6)
    assert (scan.range_min, scan.range_max) == (pytest.approx(0.02), pytest.approx(5.6))
    assert math.isinf(max(scan.ranges))  # no return is +inf (REP 117)
    assert (odom.header.frame_id, odom.child_frame_id) == ('odom', 'base_link')
    assert (truth.header.frame_id, truth.child_frame_id) == ('map', 'base_link')
    assert list(joints.name) == list(JOINT_NAMES) and len(joints.position) == len(JOINT_NAMES)
    assert 'HeadYaw' in joints.name and 'RKneePitch' in joints.name
    times = [seconds(c.clock) for c in clocks]
    assert all(b > a for a, b in zip(times, times[1:]))
    assert status.collisions == 0


def test_laser_sees_the_first_obstacle_at_the_right_range_and_bearing(ros_graph):
    start_sim(ros_graph)
    scan = ros_graph.wait_for_messages('/scan', LaserScan, qos=qos_profile_sensor_data, timeout=30.0)[0]
    scenario = load_scenario('paper_two_obstacles')
    ranges = np.array(scan.ranges)
    angles = scan.angle_min + scan.angle_increment * np.arange(len(ranges))
    expected = scenario.ray_ranges((scenario.start.x, scenario.start.y), angles, scan.range_max)
    seen = np.isfinite(ranges) & np.isfinite(expected)
    assert seen.sum() > 10
    np.testing.assert_allclose(ranges[seen], expected[seen], atol=0.05)
    cylinder = scenario.obstacles[0]
    centre_distance = math.hypot(cylinder.x, cylinder.y)
    assert ranges[np.isfinite(ranges)].min() == pytest.approx(centre_distance - cylinder.radius, abs=0.03)
    # The cylinder's bearing is the middle of the beams it returns, not the nearest beam: near its closest point
    # the range changes by millimetres over degrees, so 0.01 m of noise moved the nearest beam 3.3 degrees off
    # in one CI run (4 % of scans beyond 3 degrees); the middle of its 27 beams stays within 0.5 degrees.
    on_cylinder = np.isfinite(ranges) & (ranges < centre_distance)
    assert angles[on_cylinder].mean() == pytest.approx(math.atan2(cylinder.y, cylinder.x), abs=math.radians(1))


def test_cmd_vel_moves_the_robot_odom_drifts_and_the_watchdog_stops_it(ros_graph):
    start_sim(ros_graph, 'motion_noise_q:=0.05')
    commands = ros_graph.node.create_publisher(Twist, '/cmd_vel', 10)
    truths = ros_graph.subscribe('/sim/ground_truth', Odometry)
    odoms = ros_graph.subscribe('/odom', Odometry)
    ros_graph.spin_until(lambda: truths and odoms, 30.0, 'the first poses')
    forward = Twist()
    forward.linear.x = 0.1
    timer = ros_graph.node.create_timer(0.05, lambda: commands.publish(forward))
    ros_graph.spin_until(lambda: truths[-1].pose.pose.position.x > 0.3, 60.0, 'the robot to walk 0.3 m')
    ros_graph.node.destroy_timer(timer)
    stopped_at = seconds(truths[-1].header.stamp)
    ros_graph.spin_until(lambda: seconds(truths[-1].header.stamp) > stopped_at + 2.0, 30.0, '2 s of sim time')
    late = [t for t in truths if seconds(t.header.stamp) > stopped_at + 0.6]
    xs = [t.pose.pose.position.x for t in late]
    assert max(xs) - min(xs) < 1e-9, 'the watchdog must stop the robot 0.5 s after the last command'
    odom_x = odoms[-1].pose.pose.position.x
    true_x = truths[-1].pose.pose.position.x
    assert odom_x == pytest.approx(true_x, abs=0.2)
    assert abs(odoms[-1].pose.pose.position.y) < 1e-9   # odometry believes it walked straight
    assert abs(truths[-1].pose.pose.position.y) > 1e-4  # the truth drifted


def test_a_broken_scenario_refuses_to_start_naming_the_field(ros_graph, tmp_path):
    import subprocess
    import sys
    broken = tmp_path / 'broken.yaml'
    broken.write_text('name: broken\nstart: {x: 0.0, y: 0.0}\ngoal: {x: two, y: 0.0}\nobstacles: []\n'
                      'landmarks: []\nmotion_noise_q: 0.02\n')
    result = subprocess.run([sys.executable, '-m', MODULE, '--ros-args', '-p', f'scenario:={broken}'],
                            capture_output=True, text=True, timeout=60, env=ros_graph.env)
    assert result.returncode == 2
    assert 'goal' in result.stderr and str(broken) in result.stderr
