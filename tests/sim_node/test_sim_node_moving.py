"""nao_sim with moving obstacles in a real rclpy graph: /sim/obstacles in sim time, the laser sees them move."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from nao_foql_msgs.msg import SimStatus
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import Marker, MarkerArray

from nao_foql_sim.scenario import load_scenario

MODULE = 'nao_foql_sim.sim_node'
START = (0.2, -0.1, 0.2)   # not the origin: the markers are in `map` (the start pose), like /sim/ground_truth
ROOM = f"""\
name: moving_room
start: {{x: {START[0]}, y: {START[1]}, yaw: {START[2]}}}
goal: {{x: 3.0, y: 0.0}}
obstacles:
  - {{shape: cylinder, radius: 0.2, height: 1.7,
     motion: {{waypoints: [[1.2, -1.0], [1.2, 1.0]], speed: 0.4, mode: pingpong, start_delay: 0.2}}}}
  - {{shape: box, size: [0.3, 0.4, 1.0], yaw: 0.3,
     motion: {{waypoints: [[2.4, 1.5], [2.4, -1.5]], speed: 0.5, mode: loop}}}}
"""


def to_map(xy):
    dx, dy = xy[0] - START[0], xy[1] - START[1]
    c, s = math.cos(START[2]), math.sin(START[2])
    return (c * dx + s * dy, -s * dx + c * dy)


def to_world(x, y, yaw):
    c, s = math.cos(START[2]), math.sin(START[2])
    return START[0] + c * x - s * y, START[1] + s * x + c * y, yaw + START[2]


def seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def test_sim_obstacles_move_in_sim_time_from_the_first_step_and_the_laser_sees_them(ros_graph, tmp_path):
    path = tmp_path / 'moving_room.yaml'
    path.write_text(ROOM)
    scenario = load_scenario(path)
    ros_graph.start_module('nao_sim', MODULE, '--ros-args', '-p', 'real_time_factor:=4.0', '-p', 'seed:=3',
                           '-p', f'scenario:={path}')
    obstacles = ros_graph.subscribe('/sim/obstacles', MarkerArray)
    scans = ros_graph.subscribe('/scan', LaserScan, qos=qos_profile_sensor_data)
    truths = ros_graph.subscribe('/sim/ground_truth', Odometry)
    statuses = ros_graph.subscribe('/sim/status', SimStatus)
    ros_graph.spin_until(lambda: len(obstacles) >= 5 and statuses, 30.0, 'obstacles and a status')

    # before the robot's first step: at waypoint 0, the obstacles' clock not started
    assert math.isnan(statuses[0].obstacle_clock_start)
    first = obstacles[0].markers
    assert [m.id for m in first] == [0, 1] and {m.header.frame_id for m in first} == {'map'}
    assert [m.type for m in first] == [Marker.CYLINDER, Marker.CUBE]
    assert (first[0].scale.x, first[0].scale.y, first[0].scale.z) == pytest.approx((0.4, 0.4, 1.7))
    assert (first[1].scale.x, first[1].scale.y, first[1].scale.z) == pytest.approx((0.3, 0.4, 1.0))
    assert first[1].pose.orientation.z == pytest.approx(math.sin((0.3 - START[2]) / 2))   # yaw in map
    for message in obstacles[:5]:
        for marker, xy in zip(message.markers, [(1.2, -1.0), (2.4, 1.5)]):
            assert (marker.pose.position.x, marker.pose.position.y) == pytest.approx(to_map(xy), abs=1e-9)
    stamps = [seconds(message.markers[0].header.stamp) for message in obstacles]
    np.testing.assert_allclose(np.diff(stamps), 0.1, atol=1e-6)   # 10 Hz of sim time

    # the robot's first step starts the obstacles' clock
    commands = ros_graph.node.create_publisher(Twist, '/cmd_vel', 10)
    forward = Twist()
    forward.linear.x = 0.05
    timer = ros_graph.node.create_timer(0.02, lambda: commands.publish(forward))
    ros_graph.spin_until(lambda: math.isfinite(statuses[-1].obstacle_clock_start), 30.0, 'the obstacles clock')
    clock_start = statuses[-1].obstacle_clock_start
    ros_graph.spin_until(lambda: seconds(obstacles[-1].markers[0].header.stamp) > clock_start + 3.0, 60.0,
                         '3 s of the obstacles moving')
    ros_graph.node.destroy_timer(timer)
    assert clock_start >= stamps[4]

    moved = 0
    for message in obstacles:
        stamp = seconds(message.markers[0].header.stamp)
        t = max(stamp - clock_start, 0.0)
        for marker, obstacle in zip(message.markers, scenario.obstacles):
            expected = to_map(obstacle.motion.position(t))
            assert (marker.pose.position.x, marker.pose.position.y) == pytest.approx(expected, abs=1e-6)
            assert seconds(marker.header.stamp) == stamp
        moved += t > 0.2
    assert moved >= 25

    # the laser sees the walker where it is at the scan's sim time
    truth_at = {truth.header.stamp.sec * 10**9 + truth.header.stamp.nanosec: truth for truth in truths}
    bearings = []
    checked = 0
    for scan in scans:
        stamp = scan.header.stamp.sec * 10**9 + scan.header.stamp.nanosec
        t = stamp * 1e-9 - clock_start
        if t < 0.5 or stamp not in truth_at:
            continue
        pose = truth_at[stamp].pose.pose
        x, y, yaw = to_world(pose.position.x, pose.position.y,
                             2.0 * math.atan2(pose.orientation.z, pose.orientation.w))
        ranges = np.array(scan.ranges)
        angles = scan.angle_min + scan.angle_increment * np.arange(len(ranges))
        expected = scenario.ray_ranges((x, y), angles + yaw, scan.range_max, t=t)
        both = np.isfinite(ranges) & np.isfinite(expected)
        assert both.sum() >= 20
        assert np.median(np.abs(ranges[both] - expected[both])) < 0.02
        # the returns on the walker's surface (within 3 cm, the range noise is 1 cm) are centred on it
        walker = scenario.obstacles[0].motion.position(t)
        valid = np.isfinite(ranges)
        points = np.column_stack([x + ranges[valid] * np.cos(angles[valid] + yaw),
                                  y + ranges[valid] * np.sin(angles[valid] + yaw)])
        on_walker = np.abs(np.hypot(*(points - walker).T) - 0.2) < 0.03
        assert on_walker.sum() >= 5
        bearings.append((math.atan2(walker[1] - y, walker[0] - x) - yaw, float(np.mean(angles[valid][on_walker]))))
        checked += 1
    assert checked >= 10
    seen, truth = np.array(bearings)[:, 1], np.array(bearings)[:, 0]
    np.testing.assert_allclose(seen, truth, atol=math.radians(2))   # the laser sees the walker where it is
    assert seen.max() - seen.min() > math.radians(30)               # ... and it moves across the scan
