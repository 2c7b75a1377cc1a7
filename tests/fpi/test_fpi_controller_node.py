"""fpi_controller in a real rclpy graph: a fake pose publisher, /cmd_vel, the watchdog, bad parameters."""
import subprocess
import sys

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, Twist
from nao_foql_msgs.msg import TrackingError
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
MODULE = 'nao_fpi_controller.fpi_controller_node'


def pose_message(graph, x, y):
    msg = PoseWithCovarianceStamped()
    msg.header.frame_id = 'map'
    msg.header.stamp = graph.node.get_clock().now().to_msg()
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    msg.pose.pose.orientation.w = 1.0
    return msg


def publish_goal(graph, x, y):
    publisher = graph.node.create_publisher(PoseStamped, '/goal_pose', LATCHED)
    goal = PoseStamped()
    goal.header.frame_id = 'map'
    goal.pose.position.x, goal.pose.position.y = x, y
    goal.pose.orientation.w = 1.0
    publisher.publish(goal)
    return publisher


def test_drives_toward_the_goal_then_watchdog_stops_it(ros_graph):
    ros_graph.start_module('fpi_controller', MODULE)
    publish_goal(ros_graph, 2.0, 0.0)
    poses = ros_graph.node.create_publisher(PoseWithCovarianceStamped, '/slam/pose', 10)
    pose_timer = ros_graph.node.create_timer(0.1, lambda: poses.publish(pose_message(ros_graph, 0.0, 0.0)))
    commands = ros_graph.subscribe('/cmd_vel', Twist)
    errors = ros_graph.subscribe('/fpi/error', TrackingError)
    ros_graph.spin_until(lambda: any(c.linear.x > 0.05 for c in commands), 30.0, 'a forward /cmd_vel')
    moving = next(c for c in commands if c.linear.x > 0.05)
    assert abs(moving.linear.y) < 1e-6 and abs(moving.angular.z) < 1e-6  # goal straight ahead
    ros_graph.spin_until(lambda: errors, 10.0, '/fpi/error')
    assert errors[-1].header.frame_id == 'base_link'
    assert errors[-1].longitudinal_error > 0.0 and not errors[-1].goal_reached

    ros_graph.node.destroy_timer(pose_timer)  # the pose goes stale
    commands.clear()
    ros_graph.spin_until(lambda: len(commands) >= 3 and all(c.linear.x == 0.0 for c in commands[-3:]),
                         10.0, 'zero /cmd_vel after the pose went stale')
    process = ros_graph.processes[0]
    ros_graph.spin_until(lambda: 'stale' in process.log_tail(), 10.0, 'the watchdog saying why')


def test_empty_path_holds_the_robot(ros_graph):
    ros_graph.start_module('fpi_controller', MODULE)
    publish_goal(ros_graph, 2.0, 0.0)
    poses = ros_graph.node.create_publisher(PoseWithCovarianceStamped, '/slam/pose', 10)
    ros_graph.node.create_timer(0.1, lambda: poses.publish(pose_message(ros_graph, 0.0, 0.0)))
    commands = ros_graph.subscribe('/cmd_vel', Twist)
    ros_graph.spin_until(lambda: any(c.linear.x > 0.05 for c in commands), 30.0, 'a forward /cmd_vel')
    paths = ros_graph.node.create_publisher(Path, '/foql/path', LATCHED)
    empty = Path()
    empty.header.frame_id = 'map'
    paths.publish(empty)
    process = ros_graph.processes[0]
    ros_graph.spin_until(lambda: 'holding still' in process.log_tail(), 10.0, 'the hold message')
    commands.clear()
    ros_graph.spin_until(lambda: len(commands) >= 5, 10.0, 'commands after the hold')
    assert all(c.linear.x == 0.0 and c.linear.y == 0.0 and c.angular.z == 0.0 for c in commands)


def test_refuses_to_start_with_a_gain_outside_the_range(ros_graph):
    result = subprocess.run([sys.executable, '-m', MODULE, '--ros-args', '-p', 'kp_lateral:=2.5'],
                            capture_output=True, text=True, timeout=60, env=ros_graph.env)
    assert result.returncode == 2
    assert 'kp_lateral' in result.stderr and '2.5' in result.stderr
