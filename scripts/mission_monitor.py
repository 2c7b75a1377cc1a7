"""What bringup watches during a mission, how it judges it, and the run report it writes from it.

It listens like any other node (ground truth only exists in simulation and is
used here for evaluation, never by the robot's nodes), keeps the trajectories,
alerts, plans and safety stops, and turns them into summary.json and report.png
(the paper's Fig. 17: desired, true and FastSLAM paths, landmarks with
covariance ellipses, obstacles with their danger areas, where the monitor
triggered and where the safety stop fired).

The verdict (`outcome()`) is truth over belief. The goal is the one in force on
/foql/goal (the planner's, after validation). In simulation the goal is reached
when the controller believes so (its pose estimate within its own tolerance)
AND the true pose lies within GOAL_TOLERANCE_M of the goal; a controller that
believes it arrived while the robot is farther than that, or a pose estimate
that stays more than LOST_TOLERANCE_M from the truth for LOST_DURATION_S, ends
the run as a belief/truth disagreement. On a real robot there is no ground
truth: the verdict is the robot's belief, and the summary says so.
"""
import dataclasses
import math
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import (GoalStatus, LandmarkArray, LearningStats, ObstacleAlert, SafetyStatus, SimStatus,
                               TrackingError)
from nav_msgs.msg import Odometry, Path
from visualization_msgs.msg import MarkerArray

from nao_foql_planner.qos import GOAL_STATUS_QOS, LATCHED
from nao_foql_sim.motion import clock_time

SAFE_DISTANCE_M = 0.3
GOAL_TOLERANCE_M = 0.15
"""True pose within this of the goal: reached. The controller stops within 0.05 m by its own estimate, and
FastSLAM's error in a mission is typically 0.02-0.04 m (README), so an honest arrival is well inside it."""
LOST_TOLERANCE_M = 0.5
WALKED_SAMPLE_S = 0.5   # one NAO footstep (the simulator's STEP_PERIOD_S)
MOVING_SPEED_M_S = 0.02  # faster than this between two true poses: walking (nao_foql_sim's STANDING_SPEED_M_S)
LOST_DURATION_S = 2.0
"""A pose estimate this far from the truth for this long (sim time) is a lost robot, whatever it believes."""
SAME_GOAL_M = 0.01
EXIT_REACHED, EXIT_FAILED, EXIT_TIMEOUT, EXIT_UNREACHABLE, EXIT_DISAGREEMENT, EXIT_COLLISION = 0, 1, 2, 3, 4, 5


def stamp_s(header):
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class MissionMonitor:
    def __init__(self, node, scenario):
        self.node = node
        self.scenario = scenario
        start = scenario.start
        self._cos, self._sin = math.cos(start.yaw), math.sin(start.yaw)
        self.goal_map = self.world_to_map(np.array([scenario.goal]))[0]  # the goal bringup publishes
        self.goal_in_force = None       # (x, y) in map from /foql/goal
        self.goal_in_force_stamp = None
        self.belief_reached = None      # the goal (x, y) the controller says it reached, or None
        self.reached_at = None          # sim time of the controller's first goal_reached for the goal in force
        self.unreachable_reason = None
        self.goal_rejections = []
        self.safety_stops = []          # (sim time, reason, closest) each time the safety stop engaged
        self._safety_stopped = False
        self._lost_since = None
        self.lost = None                # (sim time, error) once the estimate stayed too far from the truth
        self.true_path = []      # (t, x, y, yaw) in map
        self.slam_path = []      # (t, x, y, yaw) in map
        self.desired_paths = []  # list of (K, 2) arrays, map
        self.alerts = []
        self.plans = []
        self.landmarks = None
        self.obstacle_tracks = {}  # moving obstacle id -> [(t, x, y, radius)] in map, from /sim/obstacles
        self.status = None
        self.alert_to_path_ms = []   # wall time from an alert's publication to receiving the path it caused
        self._alerts_published = {}  # alert stamp (ns) -> its source timestamp (ns, system clock)
        self._paths_received = {}    # path stamp (ns) -> when it was received, for a path ahead of its alert
        self._measured_alerts = set()
        node.create_subscription(Odometry, '/sim/ground_truth', self._on_truth, 10)
        node.create_subscription(PoseWithCovarianceStamped, '/slam/pose', self._on_slam, 10)
        node.create_subscription(Path, '/foql/path', self._on_path, LATCHED)
        node.create_subscription(ObstacleAlert, '/foql/alert', self._on_alert, LATCHED)
        node.create_subscription(LearningStats, '/foql/stats', self._on_stats, 10)
        node.create_subscription(TrackingError, '/fpi/error', self._on_error, 10)
        node.create_subscription(LandmarkArray, '/slam/landmarks', self._on_landmarks, 10)
        node.create_subscription(SimStatus, '/sim/status', self._on_status, 10)
        node.create_subscription(PoseStamped, '/foql/goal', self._on_goal, LATCHED)
        node.create_subscription(GoalStatus, '/foql/goal_status', self._on_goal_status, GOAL_STATUS_QOS)
        node.create_subscription(SafetyStatus, '/safety_stop/state', self._on_safety, 10)
        node.create_subscription(MarkerArray, '/sim/obstacles', self._on_obstacles, 10)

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
        sample = (stamp_s(msg.header), pose.position.x, pose.position.y, yaw_of(pose.orientation))
        self.slam_path.append(sample)
        if self.true_path and self.lost is None:
            error = math.hypot(self.true_path[-1][1] - sample[1], self.true_path[-1][2] - sample[2])
            if error <= LOST_TOLERANCE_M:
                self._lost_since = None
            elif self._lost_since is None:
                self._lost_since = sample[0]
            elif sample[0] - self._lost_since >= LOST_DURATION_S:
                self.lost = (sample[0], error)

    def _on_obstacles(self, msg):
        """The moving obstacles' true poses (evaluation only, as /sim/ground_truth), for the report's tracks."""
        for marker in msg.markers:
            if marker.header.frame_id == 'map':
                self.obstacle_tracks.setdefault(marker.id, []).append(
                    (stamp_s(marker.header), marker.pose.position.x, marker.pose.position.y,
                     max(marker.scale.x, marker.scale.y) / 2.0))

    def _on_goal(self, msg):
        goal = np.array([msg.pose.position.x, msg.pose.position.y])
        self.goal_in_force, self.goal_in_force_stamp = goal, stamp_s(msg.header)
        self.unreachable_reason = None
        if self.belief_reached is not None and not self._same(self.belief_reached, goal):
            self.belief_reached, self.reached_at = None, None

    def _on_goal_status(self, msg):
        if msg.status == GoalStatus.REJECTED:
            self.goal_rejections.append(msg.reason)
        elif msg.status == GoalStatus.UNREACHABLE and self.goal_in_force_stamp is not None \
                and abs(stamp_s(msg.goal.header) - self.goal_in_force_stamp) < 1e-9:
            self.unreachable_reason = msg.reason

    def _on_safety(self, msg):
        if msg.reason == 'no command':
            return  # the controller silent (starting, or stopped by bringup) is no safety event
        if msg.stopped and not self._safety_stopped:
            t = self.status.sim_time if self.status is not None else stamp_s(msg.header)
            pose = self.true_path[-1][1:3] if self.true_path else (self.slam_path[-1][1:3] if self.slam_path
                                                                   else (math.nan, math.nan))
            self.safety_stops.append({'stamp': stamp_s(msg.header), 'reason': msg.reason,
                                      'closest_m': float(msg.closest_m), 'x': float(pose[0]), 'y': float(pose[1]),
                                      'sim_time': float(t)})
        self._safety_stopped = msg.stopped

    @staticmethod
    def _same(a, b):
        return float(np.hypot(*(np.asarray(a) - np.asarray(b)))) <= SAME_GOAL_M

    def _on_path(self, msg, info):
        """The path answers the alert with its stamp (the planner stamps it so): the latency runs from the
        alert's publication to this path's reception, both DDS timestamps of the one host's system clock, so a
        path taken before its alert (two topics, either order in this executor) is measured too."""
        key = stamp_ns(msg.header)
        published = self._alerts_published.pop(key, None)
        if published is not None:
            self.alert_to_path_ms.append((info['received_timestamp'] - published) * 1e-6)
        else:
            self._paths_received.setdefault(key, info['received_timestamp'])
        if msg.poses:
            self.desired_paths.append(np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses]))

    def _on_alert(self, msg, info):
        if msg.triggered:
            key = stamp_ns(msg.header)
            received = self._paths_received.pop(key, None)
            if received is not None:
                self.alert_to_path_ms.append((received - info['source_timestamp']) * 1e-6)
            elif key not in self._measured_alerts:
                self._alerts_published[key] = info['source_timestamp']
            self._measured_alerts.add(key)
            self.alerts.append({'stamp': stamp_s(msg.header), 'd_ro': msg.d_ro,
                                'x': msg.robot_pose.position.x, 'y': msg.robot_pose.position.y})

    def _on_stats(self, msg):
        self.plans.append({
            'algorithm': msg.algorithm, 'success': msg.success, 'message': msg.message,
            'episodes': msg.episodes, 'episode_optimal': msg.episode_optimal if msg.episode_optimal >= 0 else None,
            'plan_time_ms': msg.planning_time_ms, 'path_steps': msg.path_steps,
            'triggered_at': self.alerts[-1] if self.alerts else None})

    def _on_error(self, msg):
        if msg.goal_reached:
            if self.belief_reached is None:
                self.reached_at = stamp_s(msg.header)
            self.belief_reached = np.array([msg.goal.x, msg.goal.y])

    def _on_landmarks(self, msg):
        self.landmarks = msg

    def _on_status(self, msg):
        self.status = msg

    @property
    def goal(self):
        """The goal in force, or the one bringup published until the planner has accepted it."""
        return self.goal_in_force if self.goal_in_force is not None else self.goal_map

    @property
    def has_truth(self):
        return bool(self.true_path)

    @property
    def believes_reached(self):
        return self.belief_reached is not None and self.goal_in_force is not None \
            and self._same(self.belief_reached, self.goal_in_force)

    def distance_to_goal(self, source=None):
        """Distance of the latest pose of `source` (default: the truth if any, else the estimate) to the goal."""
        source = source if source is not None else (self.true_path or self.slam_path)
        if not source:
            return None
        return float(math.hypot(source[-1][1] - self.goal[0], source[-1][2] - self.goal[1]))

    def outcome(self):
        """(exit code, line) once the mission is decided, else None (see the module docstring)."""
        if self.unreachable_reason is not None:
            return EXIT_UNREACHABLE, f'goal unreachable: {self.unreachable_reason}'
        if self.goal_in_force is None and self.goal_rejections:
            return EXIT_UNREACHABLE, f'goal rejected: {self.goal_rejections[-1]}'
        if self.lost is not None:
            return EXIT_DISAGREEMENT, (f'belief and truth disagree: the pose estimate stayed more than '
                                       f'{LOST_TOLERANCE_M} m from the true pose for {LOST_DURATION_S:g} s '
                                       f'({self.lost[1]:.2f} m at t = {self.lost[0]:.1f} s)')
        if not self.believes_reached:
            return None
        if not self.has_truth:
            return EXIT_REACHED, (f'goal reached by the robot\'s own estimate (no ground truth on a real robot): '
                                  f'{self.progress_line()}')
        error = self.distance_to_goal(self.true_path)
        if error > GOAL_TOLERANCE_M:
            return EXIT_DISAGREEMENT, (f'belief and truth disagree: the controller believes it reached the goal '
                                       f'({self.goal[0]:.2f}, {self.goal[1]:.2f}) but the robot is {error:.2f} m '
                                       f'from it (tolerance {GOAL_TOLERANCE_M} m)')
        collisions = self.status.collisions if self.status is not None else 0
        if collisions:
            return EXIT_COLLISION, f'goal reached with {collisions} collision(s): {self.progress_line()}'
        return EXIT_REACHED, f'goal reached: {self.progress_line()}'

    @property
    def reached_goal(self):
        """The verdict: the true pose at the goal in simulation, the robot's belief on a real robot."""
        decided = self.outcome()
        return decided is not None and decided[0] in (EXIT_REACHED, EXIT_COLLISION)

    def phase(self):
        if self.unreachable_reason is not None:
            return 'goal unreachable'
        if self.believes_reached:
            truth = self.distance_to_goal(self.true_path) if self.has_truth else None
            return 'goal reached' if truth is None or truth <= GOAL_TOLERANCE_M else 'believes the goal reached'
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
        truth = np.array(self.true_path)
        points = self.map_to_world(truth[:, 1:3])
        # Moving obstacles where they were when each true pose was taken (the simulator's obstacle clock).
        clock_start = self.status.obstacle_clock_start if self.status is not None else math.nan
        return float(np.min(self.scenario.clearance(points, t=clock_time(truth[:, 0], clock_start))))

    def min_clearance_to_moving_while_moving(self):
        """Issue 12's measure: the smallest distance from the true pose to a moving obstacle's surface, over the
        poses the robot had walked to (over MOVING_SPEED_M_S since the previous pose); None without moving
        obstacles or walking. A body that walks into a robot standing still does not count against it."""
        moving = tuple(o for o in self.scenario.obstacles if o.motion is not None)
        if not moving or len(self.true_path) < 2:
            return None
        truth = np.array(self.true_path)
        steps = np.diff(truth[:, 0])
        speeds = np.hypot(*np.diff(truth[:, 1:3], axis=0).T) / np.where(steps > 0, steps, np.inf)
        walking = np.concatenate([[False], speeds > MOVING_SPEED_M_S])
        if not walking.any():
            return None
        clock_start = self.status.obstacle_clock_start if self.status is not None else math.nan
        only_moving = dataclasses.replace(self.scenario, obstacles=moving, landmarks=())
        points = self.map_to_world(truth[walking, 1:3])
        return float(np.min(only_moving.clearance(points, t=clock_time(truth[walking, 0], clock_start))))

    def walked_length(self):
        """Length of the true path from the goal's acceptance to its arrival (or the last pose) [m], sampled
        once per footstep (WALKED_SAMPLE_S): the truth carries the simulator's motion noise at every 20 ms
        physics step, whose tiny back-and-forth summed at that rate made a 2.55 m walk 4.33 m long."""
        if not self.true_path or self.goal_in_force_stamp is None:
            return None
        truth = np.array(self.true_path)
        end = self.reached_at if self.reached_at is not None else math.inf
        walked = truth[(truth[:, 0] >= self.goal_in_force_stamp) & (truth[:, 0] <= end)]
        if len(walked) < 2:
            return 0.0
        samples = np.arange(walked[0, 0], walked[-1, 0], WALKED_SAMPLE_S)
        index = np.append(np.searchsorted(walked[:, 0], samples), len(walked) - 1)
        return float(np.hypot(*np.diff(walked[index, 1:3], axis=0).T).sum())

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
        return {
            'scenario': self.scenario.name,
            'goal': [float(v) for v in self.goal],
            'reached_goal': bool(self.reached_goal),
            'verdict_source': 'ground_truth' if self.has_truth else 'belief',
            'belief_reached_goal': bool(self.believes_reached),
            'goal_tolerance_m': GOAL_TOLERANCE_M,
            'unreachable_reason': self.unreachable_reason,
            'goal_rejections': self.goal_rejections,
            'collisions': int(self.status.collisions) if self.status is not None else None,
            'collisions_hit_standing': int(self.status.collisions_hit_standing) if self.status is not None else None,
            'min_clearance_m': self.min_clearance(),
            'min_clearance_moving_m': self.min_clearance_to_moving_while_moving(),
            'sim_time_s': float(self.status.sim_time) if self.status is not None else None,
            'goal_accepted_s': self.goal_in_force_stamp,  # sim time of the planner's acceptance (its stamp)
            'time_to_goal_s': (self.reached_at - self.goal_in_force_stamp
                               if self.reached_at is not None and self.goal_in_force_stamp is not None else None),
            'walked_length_m': self.walked_length(),
            'wall_time_s': float(wall_time_s),
            'final_goal_error_m': self.distance_to_goal(self.true_path) if self.has_truth else None,
            'final_goal_error_belief_m': self.distance_to_goal(self.slam_path),
            'slam_rmse_m': self.slam_rmse(),
            'safety_stops': self.safety_stops,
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
        hi = np.maximum(outline.max(axis=0), self.goal) + 0.6
        grid_x, grid_y = np.meshgrid(np.linspace(lo[0], hi[0], 300), np.linspace(lo[1], hi[1], 200))
        # The static room as a danger map; the moving obstacles as their tracks (below).
        static = dataclasses.replace(self.scenario, obstacles=tuple(o for o in self.scenario.obstacles
                                                                    if o.motion is None))
        clearance = static.clearance(self.map_to_world(np.column_stack([grid_x.ravel(), grid_y.ravel()])))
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
        for index, track in enumerate(self.obstacle_tracks.values()):
            track = np.array(track)
            age = (track[:, 0] - track[0, 0]) / max(track[-1, 0] - track[0, 0], 1e-9)
            colours = np.zeros((len(track), 4))
            colours[:, 0], colours[:, 3] = 0.85, 0.08 + 0.6 * age  # faded by time: the oldest faintest
            axes.scatter(track[:, 1], track[:, 2], s=6, c=colours, lw=0,
                         label='moving obstacle (faded by time)' if index == 0 else None)
            axes.add_patch(plt.Circle(track[-1, 1:3], track[-1, 3], color=(0.85, 0.0, 0.0, 0.7)))
        axes.plot(0.0, 0.0, 'ko', label='start')
        for index, stop in enumerate(self.safety_stops):
            axes.plot(stop['x'], stop['y'], 'ms', ms=8, fillstyle='none',
                      label=f'safety stop ({stop["reason"]})' if index == 0 else None)
        axes.plot(*self.goal, 'bx', ms=10, mew=2, label='goal')
        axes.set_aspect('equal')
        axes.set_xlabel('x [m] (map)')
        axes.set_ylabel('y [m] (map)')
        axes.set_title(f'{self.scenario.name}: {self.phase()}')
        axes.legend(loc='best', fontsize=8)
        axes.grid(True, alpha=0.3)
        figure.tight_layout()
        figure.savefig(path, dpi=110)
        plt.close(figure)
