"""ROS node `foql_planner`: on /foql/alert, learn an avoidance path and publish it on /foql/path.

The obstacle points are the alert's laser returns (map frame) plus, if enabled,
the FastSLAM landmarks near the robot. The path is latched (TRANSIENT_LOCAL), so
a late `ros2 topic echo /foql/path` receives the current plan. A failed plan
publishes an empty path, which the controller takes as "hold still", and the
reason on /foql/stats: the robot is never sent into the danger area.
"""
import math
import sys

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import LandmarkArray, LearningStats, ObstacleAlert
from nao_foql_msgs.srv import PlanPath
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from nao_foql_planner.config import PlannerConfig
from nao_foql_planner.learner import ALGORITHMS
from nao_foql_planner.planning import plan
from nao_foql_planner.ros_main import run_node

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def path_message(points, stamp):
    """A nav_msgs/Path in `map`, each waypoint facing the next one."""
    msg = Path()
    msg.header.frame_id = 'map'
    msg.header.stamp = stamp
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    headings = np.arctan2(*np.diff(points, axis=0).T[::-1]) if len(points) > 1 else np.zeros(0)
    headings = np.append(headings, headings[-1] if len(headings) else 0.0)
    for (x, y), yaw in zip(points, headings):
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.z, pose.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
        msg.poses.append(pose)
    return msg


class FoqlPlannerNode(Node):
    def __init__(self):
        super().__init__('foql_planner')
        self.algorithm = self.declare_parameter('algorithm', 'foql').value
        if self.algorithm not in ALGORITHMS:
            raise ValueError(f'algorithm must be one of {tuple(ALGORITHMS)}, got {self.algorithm!r}')
        self.max_episodes = self.declare_parameter('max_episodes', 200).value
        self.seed = self.declare_parameter('seed', 0).value
        self.use_landmarks = self.declare_parameter('use_landmarks', True).value
        self.landmark_radius = self.declare_parameter('landmark_radius', 1.5).value
        for name, value, check in (('max_episodes', self.max_episodes, lambda v: isinstance(v, int) and v >= 1),
                                   ('seed', self.seed, lambda v: isinstance(v, int) and v >= 0),
                                   ('landmark_radius', self.landmark_radius,
                                    lambda v: isinstance(v, (int, float)) and v >= 0.0)):
            if not check(value):
                raise ValueError(f'parameter {name} is out of range: {value!r}')
        defaults = PlannerConfig()
        self.config = PlannerConfig(**{name: self.declare_parameter(name, getattr(defaults, name)).value
                                       for name in PlannerConfig.parameter_names()})
        self.pose = None
        self.goal = None
        self.landmarks = np.empty((0, 2))
        self.plans = 0
        self.pending_alert = None
        self.answered = None  # stamp of the last alert planned for
        self.path_publisher = self.create_publisher(Path, '/foql/path', LATCHED)
        self.stats_publisher = self.create_publisher(LearningStats, '/foql/stats', 10)
        self.create_subscription(ObstacleAlert, '/foql/alert', self.on_alert, LATCHED)
        self.create_subscription(PoseWithCovarianceStamped, '/slam/pose', self.on_pose, 10)
        self.create_subscription(LandmarkArray, '/slam/landmarks', self.on_landmarks, 10)
        self.create_subscription(PoseStamped, '/goal_pose', self.on_goal, LATCHED)
        self.create_service(PlanPath, '/foql/plan', self.on_plan_request)
        self.get_logger().info(f'algorithm {self.algorithm}, max {self.max_episodes} episodes, seed {self.seed}')

    def on_pose(self, msg):
        self.pose = np.array([msg.pose.pose.position.x, msg.pose.pose.position.y])

    def on_goal(self, msg):
        self.goal = np.array([msg.pose.position.x, msg.pose.position.y])
        if self.pending_alert is not None:
            alert, self.pending_alert = self.pending_alert, None
            self.on_alert(alert)

    def on_landmarks(self, msg):
        self.landmarks = np.array([[lm.position.x, lm.position.y] for lm in msg.landmarks]).reshape(-1, 2)

    def obstacle_points(self, alert_points, robot):
        points = np.asarray(alert_points, dtype=float).reshape(-1, 2)
        if self.use_landmarks and len(self.landmarks):
            near = self.landmarks[np.hypot(*(self.landmarks - robot).T) <= self.landmark_radius]
            points = np.vstack([points, near])
        return points

    def run_plan(self, points, robot, goal, algorithm, stamp):
        """plan() with this node's settings; returns (result, stats message)."""
        result = plan(points, robot, goal, algorithm=algorithm, max_episodes=self.max_episodes,
                      seed=self.seed + self.plans, config=self.config)
        stats = LearningStats()
        stats.header.stamp = stamp
        stats.header.frame_id = 'map'
        stats.algorithm = result.algorithm
        stats.success = result.success
        stats.message = result.message
        stats.episodes = result.episodes_run
        stats.steps_per_episode = [int(s) for s in result.steps_per_episode]
        stats.episode_optimal = -1 if result.episode_optimal is None else int(result.episode_optimal)
        stats.path_steps = int(result.path_steps)
        stats.planning_time_ms = float(result.planning_time_ms)
        stats.seed = int(result.seed)
        return result, stats

    def on_alert(self, msg):
        stamp = rclpy.time.Time.from_msg(msg.header.stamp)
        if not msg.triggered or (self.answered is not None and stamp <= self.answered):
            return  # the latched alert that the current path already answers
        if self.goal is None:
            self.get_logger().warn('obstacle alert before any goal on /goal_pose: planning when one arrives')
            self.pending_alert = msg
            return
        alert_robot = np.array([msg.robot_pose.position.x, msg.robot_pose.position.y])
        robot = self.pose if self.pose is not None else alert_robot
        points = self.obstacle_points([[p.x, p.y] for p in msg.obstacle_points], robot)
        try:
            result, stats = self.run_plan(points, robot, self.goal, self.algorithm, msg.header.stamp)
        except ValueError as error:
            self.get_logger().error(f'plan rejected its input: {error}; holding the robot')
            self.path_publisher.publish(path_message(np.empty((0, 2)), msg.header.stamp))
            return
        self.plans += 1
        self.answered = stamp
        self.stats_publisher.publish(stats)
        if not result.success:
            self.get_logger().error(f'no safe path ({result.message}): holding the robot')
            self.path_publisher.publish(path_message(np.empty((0, 2)), msg.header.stamp))
            return
        self.path_publisher.publish(path_message(result.path_xy, msg.header.stamp))
        self.get_logger().info(
            f'{result.algorithm}: {result.path_steps}-step path to ({result.target_xy[0]:.2f}, '
            f'{result.target_xy[1]:.2f}) after {result.episodes_run} episodes '
            f'(optimal from episode {result.episode_optimal}) in {result.planning_time_ms:.1f} ms'
            + (f'; {result.message}' if result.message else ''))

    def on_plan_request(self, request, response):
        algorithm = request.algorithm or self.algorithm
        robot = np.array([request.start.position.x, request.start.position.y])
        goal = np.array([request.goal.x, request.goal.y])
        points = np.array([[p.x, p.y] for p in request.obstacles]).reshape(-1, 2)
        stamp = self.get_clock().now().to_msg()
        try:
            result, stats = self.run_plan(points, robot, goal, algorithm, stamp)
        except ValueError as error:
            response.success = False
            response.message = str(error)
            return response
        response.success = result.success
        response.message = result.message
        response.path = path_message(result.path_xy, stamp)
        response.stats = stats
        return response


def main(args=None):
    return run_node(FoqlPlannerNode, 'foql_planner', args)


if __name__ == '__main__':
    sys.exit(main())
