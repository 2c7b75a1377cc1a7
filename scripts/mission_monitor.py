"""What bringup watches during a mission, and the run report it writes from it.

It listens like any other node (ground truth only exists in simulation and is
used here for evaluation, never by the robot's nodes), keeps the trajectories,
alerts and plans, and turns them into summary.json and report.png (the paper's
Fig. 17: desired, true and FastSLAM paths, landmarks with covariance ellipses,
obstacles with their danger areas, and where the monitor triggered).
"""
import math
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import LandmarkArray, LearningStats, ObstacleAlert, SimStatus, TrackingError
from nav_msgs.msg import Odometry, Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

SAFE_DISTANCE_M = 0.3
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def stamp_s(header):
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class MissionMonitor:
    def __init__(self, node, scenario):
        self.node = node
        self.scenario = scenario
        start = scenario.start
        self._cos, self._sin = math.cos(start.yaw), math.sin(start.yaw)
        self.goal_map = self.world_to_map(np.array([scenario.goal]))[0]
        self.true_path = []      # (t, x, y, yaw) in map
        self.slam_path = []      # (t, x, y, yaw) in map
        self.desired_paths = []  # list of (K, 2) arrays, map
        self.alerts = []
        self.plans = []
        self.landmarks = None
        self.status = None
        self.goal_reached = False
        self.alert_to_path_ms = []   # wall time from receiving an alert to receiving the path it caused
        self._alert_received = None
        node.create_subscription(Odometry, '/sim/ground_truth', self._on_truth, 10)
        node.create_subscription(PoseWithCovarianceStamped, '/slam/pose', self._on_slam, 10)
        node.create_subscription(Path, '/foql/path', self._on_path, LATCHED)
        node.create_subscription(ObstacleAlert, '/foql/alert', self._on_alert, LATCHED)
        node.create_subscription(LearningStats, '/foql/stats', self._on_stats, 10)
        node.create_subscription(TrackingError, '/fpi/error', self._on_error, 10)
        node.create_subscription(LandmarkArray, '/slam/landmarks', self._on_landmarks, 10)
        node.create_subscription(SimStatus, '/sim/status', self._on_status, 10)

    def world_to_map(self, xy):
        """Scenario (world) coordinates -> map frame, whose origin is the start pose."""
        shifted = np.asarray(xy, dtype=float) - [self.scenario.start.x, self.scenario.start.y]
        return np.column_stack([self._cos * shifted[:, 0] + self._sin * shifted[:, 1],
                                -self._sin * shifted[:, 0] + self._cos * shifted[:, 1]])

    def map_to_world(self, xy):
        xy = np.asarray(xy, dtype=float)
        return np.column_stack([self._cos * xy[:, 0] - self._sin * xy[:, 1] + self.scenario.start.x,
                                self._sin * xy[:, 0] + self._cos * xy[:, 1] + self.scenario.start.y])

    def publish_goal(self, publisher):
        goal = PoseStamped()
        goal.header.frame_id = 'map'
        goal.header.stamp = self.node.get_clock().now().to_msg()
        goal.pose.position.x, goal.pose.position.y = float(self.goal_map[0]), float(self.goal_map[1])
        goal.pose.orientation.w = 1.0
        publisher.publish(goal)
        self._goal_publisher = publisher  # latched: keep it alive for late subscribers

    def _on_truth(self, msg):
        pose = msg.pose.pose
        self.true_path.append((stamp_s(msg.header), pose.position.x, pose.position.y, yaw_of(pose.orientation)))

    def _on_slam(self, msg):
        pose = msg.pose.pose
        self.slam_path.append((stamp_s(msg.header), pose.position.x, pose.position.y, yaw_of(pose.orientation)))

    def _on_path(self, msg):
        if self._alert_received is not None:
            self.alert_to_path_ms.append((time.monotonic() - self._alert_received) * 1e3)
            self._alert_received = None
        if msg.poses:
            self.desired_paths.append(np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses]))

    def _on_alert(self, msg):
        if msg.triggered:
            self._alert_received = time.monotonic()
            self.alerts.append({'stamp': stamp_s(msg.header), 'd_ro': msg.d_ro,
                                'x': msg.robot_pose.position.x, 'y': msg.robot_pose.position.y})

    def _on_stats(self, msg):
        self.plans.append({
            'algorithm': msg.algorithm, 'success': msg.success, 'message': msg.message,
            'episodes': msg.episodes, 'episode_optimal': msg.episode_optimal if msg.episode_optimal >= 0 else None,
            'plan_time_ms': msg.planning_time_ms, 'path_steps': msg.path_steps,
            'triggered_at': self.alerts[-1] if self.alerts else None})

    def _on_error(self, msg):
        self.goal_reached = self.goal_reached or msg.goal_reached

    def _on_landmarks(self, msg):
        self.landmarks = msg

    def _on_status(self, msg):
        self.status = msg

    def distance_to_goal(self):
        source = self.true_path or self.slam_path
        if not source:
            return None
        return float(math.hypot(source[-1][1] - self.goal_map[0], source[-1][2] - self.goal_map[1]))

    def phase(self):
        if self.goal_reached:
            return 'goal reached'
        if self.plans:
            return 'avoiding' if self.plans[-1]['success'] else 'held: plan failed'
        if self.alerts:
            return 'planning'
        if self.slam_path or self.true_path:
            return 'walking to goal'
        return 'waiting for the robot'

    def progress_line(self):
        distance = self.distance_to_goal()
        parts = [f'phase={self.phase()}',
                 f'distance_to_goal={distance:.2f} m' if distance is not None else 'distance_to_goal=?',
                 f'plans={len(self.plans)}']
        if self.status is not None:
            parts += [f'sim_time={self.status.sim_time:.1f} s', f'collisions={self.status.collisions}']
        return ' '.join(parts)

    def min_clearance(self):
        if not self.true_path:
            return None
        points = self.map_to_world(np.array(self.true_path)[:, 1:3])
        return float(np.min(self.scenario.clearance(points)))

    def slam_rmse(self):
        """RMSE of the SLAM position against the ground truth sample nearest in time."""
        if not self.true_path or not self.slam_path:
            return None
        truth = np.array(self.true_path)
        slam = np.array(self.slam_path)
        order = np.argsort(truth[:, 0])
        truth = truth[order]
        index = np.clip(np.searchsorted(truth[:, 0], slam[:, 0]), 1, len(truth) - 1)
        nearer = np.where(np.abs(truth[index - 1, 0] - slam[:, 0]) < np.abs(truth[index, 0] - slam[:, 0]),
                          index - 1, index)
        errors = np.hypot(truth[nearer, 1] - slam[:, 1], truth[nearer, 2] - slam[:, 2])
        return float(np.sqrt(np.mean(errors ** 2)))

    def summary(self, wall_time_s):
        distance = self.distance_to_goal()
        return {
            'scenario': self.scenario.name,
            'reached_goal': bool(self.goal_reached),
            'collisions': int(self.status.collisions) if self.status is not None else None,
            'min_clearance_m': self.min_clearance(),
            'sim_time_s': float(self.status.sim_time) if self.status is not None else None,
            'wall_time_s': float(wall_time_s),
            'final_goal_error_m': distance,
            'slam_rmse_m': self.slam_rmse(),
            'alerts': self.alerts,
            'plans': self.plans,
            'foql_path_published': bool(self.desired_paths),
            'alert_to_path_ms': self.alert_to_path_ms,
        }

    def render_report(self, path):
        """Write the paper's Fig. 17 analogue for this run to path (PNG)."""
        if not self.true_path and not self.slam_path:
            raise ValueError('no pose was received, nothing to draw')
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        from matplotlib.patches import Ellipse

        figure, axes = plt.subplots(figsize=(9, 6))
        outline = self.world_to_map(self.scenario.surface_points(spacing=0.01))
        lo = np.minimum(outline.min(axis=0), [0.0, 0.0]) - 0.6
        hi = np.maximum(outline.max(axis=0), self.goal_map) + 0.6
        grid_x, grid_y = np.meshgrid(np.linspace(lo[0], hi[0], 300), np.linspace(lo[1], hi[1], 200))
        clearance = self.scenario.clearance(self.map_to_world(np.column_stack([grid_x.ravel(), grid_y.ravel()])))
        clearance = clearance.reshape(grid_x.shape)
        axes.contourf(grid_x, grid_y, clearance, levels=[-10, 0], colors=['0.3'])
        axes.contourf(grid_x, grid_y, clearance, levels=[0, SAFE_DISTANCE_M], colors=['#f4b6b6'])
        axes.plot([], [], color='#f4b6b6', lw=8, label=f'danger area (< {SAFE_DISTANCE_M} m)')
        for index, desired in enumerate(self.desired_paths):
            axes.plot(desired[:, 0], desired[:, 1], 'b.-', ms=4, lw=1, label='FOQL path' if index == 0 else None)
        if self.true_path:
            truth = np.array(self.true_path)
            axes.plot(truth[:, 1], truth[:, 2], 'k-', lw=1.5, label='true path')
        if self.slam_path:
            slam = np.array(self.slam_path)
            axes.plot(slam[:, 1], slam[:, 2], 'g--', lw=1.2, label='FastSLAM path')
        if self.landmarks is not None:
            for index, landmark in enumerate(self.landmarks.landmarks):
                covariance = np.array(landmark.covariance).reshape(2, 2)
                values, vectors = np.linalg.eigh(covariance)
                angle = math.degrees(math.atan2(vectors[1, 1], vectors[0, 1]))
                width, height = 2 * 3 * np.sqrt(np.maximum(values[::-1], 0))  # 3 sigma
                axes.add_patch(Ellipse((landmark.position.x, landmark.position.y), max(width, 0.01),
                                       max(height, 0.01), angle=angle, fill=False, color='m'))
                axes.plot(landmark.position.x, landmark.position.y, 'm+', ms=10,
                          label='landmark (3-sigma)' if index == 0 else None)
        for index, alert in enumerate(self.alerts):
            axes.plot(alert['x'], alert['y'], 'r*', ms=12,
                      label=f'monitor triggered (d_ro={alert["d_ro"]:.2f} m)' if index == 0 else None)
        axes.plot(0.0, 0.0, 'ko', label='start')
        axes.plot(*self.goal_map, 'bx', ms=10, mew=2, label='goal')
        axes.set_aspect('equal')
        axes.set_xlabel('x [m] (map)')
        axes.set_ylabel('y [m] (map)')
        axes.set_title(f'{self.scenario.name}: {self.phase()}')
        axes.legend(loc='best', fontsize=8)
        axes.grid(True, alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=110)
        plt.close(figure)
