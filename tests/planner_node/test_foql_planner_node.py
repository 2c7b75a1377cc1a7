"""foql_planner in a real rclpy graph: alert -> latched /foql/path + /foql/stats, the service, failures."""
import pathlib

import numpy as np
import pytest
from geometry_msgs.msg import Point, PoseStamped
from nao_foql_msgs.msg import LearningStats, ObstacleAlert
from nao_foql_msgs.srv import PlanPath
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
MODULE = 'nao_foql_planner.foql_planner_node'
SAFE_DISTANCE = 0.3


def pole_outline(x, y, radius=0.05, count=24):
    angles = np.linspace(0, 2 * np.pi, count, endpoint=False)
    return np.column_stack([x + radius * np.cos(angles), y + radius * np.sin(angles)])


PAPER_POINTS = np.vstack([pole_outline(0.6, 0.0), pole_outline(1.15, -0.3)])


def alert_message(points, robot=(0.2, 0.0)):
    msg = ObstacleAlert()
    msg.header.frame_id = 'map'
    msg.triggered = True
    msg.d_ro = 0.35
    msg.robot_pose.position.x, msg.robot_pose.position.y = robot
    msg.robot_pose.orientation.w = 1.0
    msg.obstacle_points = [Point(x=float(x), y=float(y)) for x, y in points]
    return msg


PARAMS_FILE = pathlib.Path(__file__).resolve().parents[2] / 'ros2_ws/src/nao_foql_planner/config/foql_planner.yaml'


def setup_planner(graph, *params):
    args = ['--ros-args', '--params-file', str(PARAMS_FILE), '-p', 'use_landmarks:=false']
    for param in params:
        args += ['-p', param]
    graph.start_module('foql_planner', MODULE, *args)
    goal_publisher = graph.node.create_publisher(PoseStamped, '/goal_pose', LATCHED)
    goal = PoseStamped()
    goal.header.frame_id = 'map'
    goal.pose.position.x = 2.0
    goal.pose.orientation.w = 1.0
    goal_publisher.publish(goal)
    alerts = graph.node.create_publisher(ObstacleAlert, '/foql/alert', LATCHED)
    graph.spin_until(lambda: alerts.get_subscription_count() > 0, 30.0, 'the planner on /foql/alert')
    graph.spin_until(lambda: goal_publisher.get_subscription_count() > 0, 30.0, 'the planner on /goal_pose')
    return alerts, goal_publisher


def path_points(path):
    return np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])


@pytest.mark.parametrize('algorithm', ['traditional', 'optimized', 'foql'])
def test_alert_gives_a_safe_latched_path_and_stats(ros_graph, algorithm):
    """With the shipped params file every learner plans a safe path on the paper's obstacles."""
    alerts, _goal = setup_planner(ros_graph, f'algorithm:={algorithm}')
    stats = ros_graph.subscribe('/foql/stats', LearningStats)
    alerts.publish(alert_message(PAPER_POINTS))
    ros_graph.spin_until(lambda: stats, 60.0, '/foql/stats')
    assert stats[0].success, stats[0].message
    assert stats[0].algorithm == algorithm
    assert stats[0].episodes == len(stats[0].steps_per_episode) > 0
    # A late subscriber (as `ros2 topic echo` started afterwards) still gets the plan.
    path = ros_graph.wait_for_messages('/foql/path', Path, qos=LATCHED)[0]
    assert path.header.frame_id == 'map'
    points = path_points(path)
    assert len(points) == stats[0].path_steps + 1
    np.testing.assert_allclose(points[0], [0.2, 0.0], atol=0.051)
    steps = np.hypot(*np.diff(points, axis=0).T)
    np.testing.assert_allclose(steps, 0.1, atol=1e-6)
    clearance = np.min(np.hypot(*(points[:, None, :] - PAPER_POINTS[None, :, :]).transpose(2, 0, 1)), axis=1)
    assert clearance.min() > SAFE_DISTANCE
    assert abs(points[-1][1]) < 1e-6 and points[-1][0] > 1.15  # back on the course beyond the obstacles


def test_unreachable_target_is_reported_and_the_robot_held(ros_graph):
    alerts, _goal = setup_planner(ros_graph)
    stats = ros_graph.subscribe('/foql/stats', LearningStats)
    cage = pole_outline(0.2, 0.0, radius=0.5, count=64)  # the robot is safe inside, the target outside
    alerts.publish(alert_message(cage))
    ros_graph.spin_until(lambda: stats, 60.0, '/foql/stats')
    assert not stats[0].success
    assert 'no safe path' in stats[0].message
    path = ros_graph.wait_for_messages('/foql/path', Path, qos=LATCHED)[0]
    assert len(path.poses) == 0  # the controller holds still on an empty path


def test_plan_service(ros_graph):
    setup_planner(ros_graph)
    request = PlanPath.Request()
    request.start.position.x = 0.2
    request.start.orientation.w = 1.0
    request.goal = Point(x=2.0, y=0.0)
    request.obstacles = [Point(x=float(x), y=float(y)) for x, y in PAPER_POINTS]
    request.algorithm = 'optimized'
    response = ros_graph.call(PlanPath, '/foql/plan', request, timeout=60.0)
    assert response.success, response.message
    assert response.stats.algorithm == 'optimized'
    assert len(response.path.poses) == response.stats.path_steps + 1


def test_unknown_algorithm_refuses_to_start(ros_graph):
    import subprocess
    import sys
    result = subprocess.run([sys.executable, '-m', MODULE, '--ros-args', '-p', 'algorithm:=sarsa'],
                            capture_output=True, text=True, timeout=60, env=ros_graph.env)
    assert result.returncode == 2
    assert 'algorithm' in result.stderr and 'sarsa' in result.stderr
