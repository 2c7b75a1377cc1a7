"""ROS node `foql_planner`: the goal in force, and on /foql/alert an avoidance path learned on the checkerboard.

Goals. This is the only node that reads /goal_pose. It applies the one goal
rule (goals.py), publishes an accepted goal on /foql/goal (latched; its stamp
identifies it) and every decision on /foql/goal_status, with one log line.
Accepting a goal cancels the plan for the previous one: the planner publishes
an empty /foql/path stamped with the new goal ("no avoidance path: walk the
straight line"), and monitor and controller, which follow /foql/goal, drop
their own state for the old goal.

Plans. On an alert for the goal in force, the board is built from the alert's
obstacle points and, if enabled, the FastSLAM landmarks, and the path (latched,
stamped with the alert's stamp) is learned with the chosen learner. The alert
carries the local obstacle map's points near the robot (obstacle_monitor owns
the map: everything seen, far sides included, at the exact positions of the
returns). /foql/local_map itself, whose cell centres are up to 1.8 cm off the
returns, serves the goal checks, where that error only makes them stricter;
its cells that hold one of the monitor's moving returns (/foql/local_map/moving,
stamped as the map) are left out of them, as the monitor leaves moving returns
out of alerts: a person walking past the goal does not make it unreachable, and
one who stands there for moved_in_scans is an obstacle like any other.

Honest ends. The goal is declared UNREACHABLE on /foql/goal_status (the
controller stands, bringup exits 3) when the goal lies in the danger area of
known obstacles for goal_blocked_timeout_s, when the referee proves that no safe
path exists on the boards of every alert for no_path_timeout_s (the robot stands
meanwhile, and the monitor raises its alert again: someone standing in the only
gap may move on), when the learner finds no safe path in
LEARNER_ATTEMPTS tries, or when the robot makes no progress (progress.py). A
robot that the controller says is at the goal (/fpi/error goal_reached, for the
goal in force) owes no progress; one that the monitor tells to stand for
something moving (/foql/yield, from any publisher: the controller stands for
any) owes none either, within a budget of its own (yield_timeout_s).
"""
import collections
import itertools
import math
import sys
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import GoalStatus, LandmarkArray, LearningStats, ObstacleAlert, TrackingError, Yield
from nao_foql_msgs.srv import PlanPath
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import PointCloud2

from nao_foql_planner import parameters
from nao_foql_planner.config import COLLISION_OPTIONS, FIS_DANGER_READINGS, OFF_BOARD_OPTIONS, PlannerConfig
from nao_foql_planner.goals import GoalRejected, GoalRules, check_goal, goal_in_map, same_goal
from nao_foql_planner import learning_loops
from nao_foql_planner.planning import EXACT, PLANNERS, plan
from nao_foql_planner.point_clouds import cloud_xy
from nao_foql_planner.qos import GOAL_STATUS_QOS, LATCHED
from nao_foql_planner.progress import ProgressRules, ProgressWatch, route_remaining
from nao_foql_planner.publishers import publisher_names
from nao_foql_planner.ros_main import run_node
from nao_foql_planner.smoothing import smooth_path

LEARNER_ATTEMPTS = 3        # seeds tried before a learner failure ends the mission
MOVING_RETURNS_KEPT = 4      # clouds kept for their maps (one is published right before each map)
PENDING_MAP_WAIT_S = 0.2     # wall time a map waits for its moving returns (published right before it)
WATCH_PERIOD_S = 0.5        # progress and blocked-goal checks
YIELD_HOLD_S = 0.25          # a yield stands the robot this long (the controller's rule, fpi_controller_node)
OCCUPIED = 100
CELL_EDGE_TOLERANCE = 1e-4   # of a cell: 2.5 um at 0.025 m, beyond float32's 0.5 um at 5 m


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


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


def occupied_cell_centres(grid: OccupancyGrid, leave_out_xy=()) -> np.ndarray:
    """(N, 2) map-frame centres of the occupied cells of an axis-aligned OccupancyGrid in `map`, but those
    that hold a point of leave_out_xy (the monitor's moving returns in this map). A point within
    CELL_EDGE_TOLERANCE of a cell's edge leaves out the cells on both sides: the grid's resolution is a
    float32, the monitor's a float64, and a return on an edge must not keep its own cell in."""
    info = grid.info
    occupied = np.asarray(grid.data, dtype=np.int8) == OCCUPIED
    leave_out = np.asarray(leave_out_xy, dtype=float).reshape(-1, 2)
    if len(leave_out):
        along = (leave_out - [info.origin.position.x, info.origin.position.y]) / info.resolution
        for shift in itertools.product((-CELL_EDGE_TOLERANCE, CELL_EDGE_TOLERANCE), repeat=2):
            cols, rows = np.floor(along + shift).astype(np.int64).T
            inside = (cols >= 0) & (cols < info.width) & (rows >= 0) & (rows < info.height)
            occupied[rows[inside] * info.width + cols[inside]] = False
    cells = np.flatnonzero(occupied)
    rows, cols = np.divmod(cells, info.width)
    return np.column_stack([info.origin.position.x + (cols + 0.5) * info.resolution,
                            info.origin.position.y + (rows + 0.5) * info.resolution])


def stamp_key(stamp):
    """A header stamp as a dict key (messages compare by value but do not hash)."""
    return stamp.sec, stamp.nanosec


SPECS = [
    parameters.Spec('algorithm', 'foql', f'learner, or the exact baseline astar: one of {", ".join(PLANNERS)}',
                    runtime=True),
    parameters.Spec('max_episodes', 200, 'learning stops here at the latest', runtime=True, low=1, high=100000),
    parameters.Spec('seed', 0, 'action-selection seed (the n-th plan uses seed + n)', runtime=True,
                    low=0, high=2 ** 31 - 1),
    parameters.Spec('use_landmarks', True, 'add FastSLAM landmarks near the robot to the obstacle points',
                    runtime=True),
    parameters.Spec('landmark_radius', 1.5, 'landmarks within this distance of the robot are used [m]',
                    runtime=True, low=0.0, high=10.0),
    parameters.Spec('max_goal_distance_m', 20.0, 'goals farther than this from the robot are refused [m]',
                    runtime=True, low=0.01, high=1000.0),
    parameters.Spec('goal_duplicate_tolerance_m', 0.01, 'a goal this close to the goal in force is the same '
                    'goal arriving again [m]', runtime=True, low=0.0001, high=1.0),
    parameters.Spec('goal_blocked_timeout_s', 3.0, 'the goal lying in the danger area this long ends the '
                    'mission as unreachable [s]', runtime=True, low=0.0, high=600.0),
    parameters.Spec('no_path_timeout_s', 15.0, 'plans finding no safe path for this long end the mission as '
                    'unreachable; before, the robot stands and the monitor raises its alert again (something in the '
                    'way may move) [s]', runtime=True, low=0.0, high=600.0),
    parameters.Spec('progress_timeout_s', 40.0, 'walking time without progress along the route after which '
                    'the goal is unreachable [s]', runtime=True, low=1.0, high=3600.0),
    parameters.Spec('yield_timeout_s', 120.0, 'time standing for moving bodies (/foql/yield) without progress '
                    'along the route after which the goal is unreachable; that time is not walking time [s]',
                    runtime=True, low=1.0, high=3600.0),
    parameters.Spec('progress_min_improvement_m', 0.1, 'a drop of the distance to the goal by this much is '
                    'progress [m]', runtime=True, low=0.001, high=10.0),
    parameters.Spec('max_plans_without_progress', 20, 'plans in a row without getting closer to the goal after '
                    'which it is unreachable', runtime=True, low=1, high=1000),
    parameters.Spec('cell_size_m', 0.1, 'checkerboard cell [m] (paper: 0.1)', runtime=True, low=0.01, high=1.0),
    parameters.Spec('margin_m', 0.4, 'board margin around the obstacle points [m] (paper: 0.4)', runtime=True,
                    low=0.0, high=5.0),
    parameters.Spec('safe_distance_m', 0.3, 'danger radius around obstacle points [m] (paper: 0.3)',
                    runtime=True, low=0.01, high=5.0),
    parameters.Spec('target_reward', 100.0, 'Eq. 6 reward of the target', runtime=True, low=1e-6, high=1e6),
    parameters.Spec('danger_reward', -100.0, 'Eq. 6 reward of the danger area', runtime=True,
                    low=-1e6, high=-1e-6),
    parameters.Spec('gamma', 0.9, 'Eq. 4 discount', runtime=True, low=0.0, high=0.999999),
    parameters.Spec('k', 2.0, 'Eq. 5 selection base (> 1)', runtime=True, low=1.000001, high=1000.0),
    parameters.Spec('danger_q', -10.0, 'Eq. 7 Q of danger states', runtime=True, low=-1e6, high=1e6),
    parameters.Spec('fis_danger_reading', 'state', f'what Eq. 7 applies to: {" | ".join(FIS_DANGER_READINGS)}',
                    runtime=True),
    parameters.Spec('collision', 'terminate', f'entering the danger area: {" | ".join(COLLISION_OPTIONS)}',
                    runtime=True),
    parameters.Spec('off_board', 'mask', f'moves off the board: {" | ".join(OFF_BOARD_OPTIONS)}', runtime=True),
    parameters.Spec('max_steps_per_episode', 200, 'step cap of an episode', runtime=True, low=1, high=1000000),
    parameters.Spec('stable_episodes', 5, 'learning stops once the greedy path stayed the same this long',
                    runtime=True, low=1, high=10000),
    parameters.Spec('path_smoothing', True, 'publish the checkerboard path smoothed (shortcuts and rounded '
                    'corners that keep safe_distance_m, smoothing.py) on /foql/path; false: the paper\'s raw '
                    'cell path. The raw path is always on /foql/path_raw', runtime=True),
    parameters.Spec('corner_radius_m', 0.3, 'largest arc radius of a smoothed corner, 0 for sharp corners '
                    '[m] (the NAO turns 0.5 rad/s at 0.16 m/s on 0.32 m)', runtime=True, low=0.0, high=5.0),
]


@dataclass(frozen=True)
class Settings:
    """Everything the node's parameters set, validated as a whole (at start and on every change)."""
    algorithm: str
    max_episodes: int
    seed: int
    path_smoothing: bool
    corner_radius_m: float
    use_landmarks: bool
    landmark_radius: float
    goal_blocked_timeout_s: float
    no_path_timeout_s: float
    planner: PlannerConfig
    goals: GoalRules
    progress: ProgressRules

    @classmethod
    def from_values(cls, values):
        if values['algorithm'] not in PLANNERS:
            raise ValueError(f'algorithm must be one of {", ".join(PLANNERS)}, got {values["algorithm"]!r}')
        planner = PlannerConfig(**{name: values[name] for name in PlannerConfig.parameter_names()})
        return cls(algorithm=values['algorithm'], max_episodes=values['max_episodes'], seed=values['seed'],
                   path_smoothing=values['path_smoothing'], corner_radius_m=values['corner_radius_m'],
                   use_landmarks=values['use_landmarks'], landmark_radius=values['landmark_radius'],
                   goal_blocked_timeout_s=values['goal_blocked_timeout_s'],
                   no_path_timeout_s=values['no_path_timeout_s'],
                   planner=planner,
                   goals=GoalRules(max_distance_m=values['max_goal_distance_m'],
                                   safe_distance_m=planner.safe_distance_m,
                                   duplicate_tolerance_m=values['goal_duplicate_tolerance_m']),
                   progress=ProgressRules(min_improvement_m=values['progress_min_improvement_m'],
                                          timeout_s=values['progress_timeout_s'],
                                          max_plans=values['max_plans_without_progress'],
                                          yield_timeout_s=values['yield_timeout_s']))


class FoqlPlannerNode(Node):
    def __init__(self):
        super().__init__('foql_planner')
        self.settings = Settings.from_values(parameters.declare(self, SPECS))
        parameters.watch(self, SPECS, Settings.from_values, self.apply_settings)
        self.pose = None            # (x, y, yaw) in map
        self.odom_in_map = None     # (x, y, yaw): the map->odom correction
        self.goal = None            # (x, y) in map of the goal in force
        self.goal_stamp = None      # its identity: when it was accepted
        self.unreachable = None     # why the goal in force was given up, or None
        self.progress = None
        self.route = None           # the avoidance path being followed for the goal in force, or None
        self.blocked_since = None   # when the goal was first seen in the danger area (node clock, s)
        self.no_path = None         # (since when, why): plans for the goal in force find no safe path
        self.map_points = np.empty((0, 2))
        self.pending_map = None                     # a /foql/local_map waiting for its moving returns
        self.pending_since = 0.0                    # since when (time.monotonic)
        self.moving_returns = collections.OrderedDict()  # the last /foql/local_map/moving clouds by stamp
        self.landmarks = np.empty((0, 2))
        self.plans = 0
        self.answered = None        # stamp of the last alert planned for
        self.goal_waiting_for_clock = None  # the last /goal_pose received while the clock read 0
        self.goal_publisher = self.create_publisher(PoseStamped, '/foql/goal', LATCHED)
        self.status_publisher = self.create_publisher(GoalStatus, '/foql/goal_status', GOAL_STATUS_QOS)
        self.path_publisher = self.create_publisher(Path, '/foql/path', LATCHED)
        self.raw_path_publisher = self.create_publisher(Path, '/foql/path_raw', LATCHED)
        self.stats_publisher = self.create_publisher(LearningStats, '/foql/stats', 10)
        # Both durabilities: a latched publisher (bringup) reaches a planner that starts late, and a volatile
        # one (RViz, `ros2 topic pub`) is incompatible with a latched subscription. A latched goal arrives
        # on both: the second is the goal in force again and changes nothing.
        self.create_subscription(PoseStamped, '/goal_pose', self.on_goal_pose, LATCHED)
        self.create_subscription(PoseStamped, '/goal_pose', self.on_goal_pose, 10)
        self.create_subscription(ObstacleAlert, '/foql/alert', self.on_alert, LATCHED)
        self.create_subscription(PoseWithCovarianceStamped, '/slam/pose', self.on_pose, 10)
        self.create_subscription(PoseStamped, '/slam/map_to_odom', self.on_map_to_odom, 10)
        self.create_subscription(OccupancyGrid, '/foql/local_map', self.on_local_map, LATCHED)
        self.create_subscription(PointCloud2, '/foql/local_map/moving', self.on_moving_returns, LATCHED)
        self.create_subscription(LandmarkArray, '/slam/landmarks', self.on_landmarks, 10)
        self.create_subscription(TrackingError, '/fpi/error', self.on_tracking, 10)
        self.create_subscription(Yield, '/foql/yield', self.on_yield, 10)
        self.create_service(PlanPath, '/foql/plan', self.on_plan_request)
        self.create_timer(WATCH_PERIOD_S, self.watch_goal)
        began = time.perf_counter()
        learning_loops.warm_up()  # compiles the learning loops, or loads them from numba's cache
        self.get_logger().info(f'algorithm {self.settings.algorithm}, max {self.settings.max_episodes} episodes, '
                               f'seed {self.settings.seed}; learning loops ready in '
                               f'{time.perf_counter() - began:.2f} s')

    def apply_settings(self, settings, changed):
        self.settings = settings
        if self.progress is not None:
            self.progress.rules = settings.progress
        self.get_logger().info(f'parameters changed ({", ".join(changed)}): they apply from the next plan')

    def now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    # --- inputs -----------------------------------------------------------------------------------------
    def on_pose(self, msg):
        pose = msg.pose.pose
        values = (pose.position.x, pose.position.y, yaw_of(pose.orientation))
        if not all(math.isfinite(v) for v in values):
            self.get_logger().warn(f'/slam/pose with a non-finite value {values} ignored', throttle_duration_sec=5.0)
            return
        self.pose = values
        if self.progress is not None:
            self.progress.update(values[:2], route_remaining(values[:2], self.route, self.goal), self.now_s())

    def on_tracking(self, msg):
        """The controller at the goal in force: no progress is owed (progress.py)."""
        if msg.goal_reached and self.progress is not None and self.unreachable is None \
                and same_goal((msg.goal.x, msg.goal.y), self.goal, self.settings.goals):
            self.progress.at_goal(self.now_s())

    def on_yield(self, msg):
        """Told to stand for something moving, or to walk out of its way (a reason with no yield): that time is
        counted apart from walking (progress.py)."""
        if (msg.yielding or msg.reason) and self.progress is not None and self.unreachable is None:
            self.progress.yield_heard(self.now_s(), YIELD_HOLD_S)

    def on_map_to_odom(self, msg):
        pose = msg.pose
        values = (pose.position.x, pose.position.y, yaw_of(pose.orientation))
        if all(math.isfinite(v) for v in values):
            self.odom_in_map = values

    def on_local_map(self, msg):
        if msg.header.frame_id != 'map' or abs(msg.info.origin.orientation.z) > 1e-9:
            self.get_logger().warn(f'/foql/local_map must be an axis-aligned grid in "map", got frame '
                                   f'"{msg.header.frame_id}": ignored', throttle_duration_sec=5.0)
            return
        if stamp_key(msg.header.stamp) in self.moving_returns:
            self.apply_local_map(msg)
            return
        if self.pending_map is not None:
            self.apply_local_map(self.pending_map)   # its cloud never came: all its cells count
        self.pending_map, self.pending_since = msg, time.monotonic()   # its cloud may still be on its way

    def on_moving_returns(self, msg):
        """The monitor's moving returns in the map of the same stamp (it publishes them right before it)."""
        try:
            if msg.header.frame_id != 'map':
                raise ValueError(f'its frame is "{msg.header.frame_id}", not "map"')
            points = cloud_xy(msg)
        except ValueError as error:
            self.get_logger().warn(f'/foql/local_map/moving ignored: {error}', throttle_duration_sec=5.0)
            return
        self.moving_returns[stamp_key(msg.header.stamp)] = points[np.all(np.isfinite(points), axis=1)]
        while len(self.moving_returns) > MOVING_RETURNS_KEPT:
            self.moving_returns.popitem(last=False)
        if self.pending_map is not None and stamp_key(self.pending_map.header.stamp) in self.moving_returns:
            self.apply_local_map(self.pending_map)

    def apply_local_map(self, grid):
        """The goal checks' obstacle points from now on: grid's occupied cells, those holding one of its own
        moving returns (the cloud of its stamp) left out. A grid whose cloud has not come when the next grid
        does, or after PENDING_MAP_WAIT_S (watch_goal), counts all its cells: a monitor that publishes none, or
        a cloud lost, makes the checks stricter and a little late, never looser. So does a second publisher
        of clouds."""
        self.pending_map = None
        moving = self.moving_returns.get(stamp_key(grid.header.stamp), ())
        if self.count_publishers('/foql/local_map/moving') > 1:   # names asked for only then: maps come at a few Hz
            publishers = self.get_publishers_info_by_topic('/foql/local_map/moving')
            self.get_logger().warn(f'{len(publishers)} publishers on /foql/local_map/moving '
                                   f'({publisher_names(publishers)}): the goal checks count every occupied cell of '
                                   f'/foql/local_map until one is left', throttle_duration_sec=10.0)
            moving = ()   # rclpy does not say who sent a cloud: one that is not the monitor's must not loosen them
        self.map_points = occupied_cell_centres(grid, moving)

    def on_landmarks(self, msg):
        self.landmarks = np.array([[lm.position.x, lm.position.y] for lm in msg.landmarks]).reshape(-1, 2)
        self.landmarks = self.landmarks[np.all(np.isfinite(self.landmarks), axis=1)]

    # --- goals ------------------------------------------------------------------------------------------
    def obstacle_distance(self, xy, extra_points=()):
        points = np.vstack([self.map_points, np.asarray(extra_points, dtype=float).reshape(-1, 2)])
        return float(np.hypot(*(points - xy).T).min()) if len(points) else math.inf

    def on_goal_pose(self, msg):
        if self.get_clock().now().nanoseconds == 0:
            # Simulated time has not started (no /clock yet): a goal stamped 0 would carry no time, and
            # bringup measures the time to the goal from this stamp. It is decided once the clock runs.
            if self.goal_waiting_for_clock is None:
                self.get_logger().info('a goal came before /clock: it is decided when the clock runs')
            self.goal_waiting_for_clock = msg
            return
        p, q = msg.pose.position, msg.pose.orientation
        try:
            goal = goal_in_map(msg.header.frame_id, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w), self.pose, self.odom_in_map)
            if same_goal(goal, self.goal, self.settings.goals):
                self.get_logger().debug(f'goal ({goal[0]:.2f}, {goal[1]:.2f}) is the goal in force: kept as it is')
                return
            robot = None if self.pose is None else self.pose[:2]
            check_goal(goal, robot, self.obstacle_distance(goal), self.settings.goals)
        except GoalRejected as why:
            kept = 'no goal in force' if self.goal is None else \
                f'the goal in force ({self.goal[0]:.2f}, {self.goal[1]:.2f}) stays'
            self.get_logger().error(f'goal rejected: {why}; {kept}')
            self.publish_status(GoalStatus.REJECTED, msg, f'{why}; {kept}')
            return
        self.accept(goal)

    def accept(self, goal):
        stamp = self.get_clock().now()
        if self.goal_stamp is not None and stamp <= self.goal_stamp:
            stamp = self.goal_stamp + rclpy.duration.Duration(nanoseconds=1)  # identities strictly increase
        cancelled = self.goal is not None and self.unreachable is None
        self.goal, self.goal_stamp, self.unreachable = np.asarray(goal, dtype=float), stamp, None
        self.blocked_since, self.route, self.no_path = None, None, None
        self.progress = ProgressWatch(self.goal, self.settings.progress, self.now_s())
        if self.pose is not None:
            self.progress.update(self.pose[:2], route_remaining(self.pose[:2], None, self.goal), self.now_s())
        accepted = self.goal_message()
        self.goal_publisher.publish(accepted)
        self.publish_path(np.empty((0, 2)), np.empty((0, 2)), stamp.to_msg())
        self.publish_status(GoalStatus.ACCEPTED, accepted, 'previous goal cancelled' if cancelled else '')
        self.get_logger().info(f'goal ({goal[0]:.2f}, {goal[1]:.2f}) accepted'
                               + ('; the plan for the previous goal is cancelled' if cancelled else ''))

    def goal_message(self):
        msg = PoseStamped()
        msg.header.frame_id = 'map'
        msg.header.stamp = self.goal_stamp.to_msg()
        msg.pose.position.x, msg.pose.position.y = float(self.goal[0]), float(self.goal[1])
        msg.pose.orientation.w = 1.0
        return msg

    def publish_status(self, status, goal, reason):
        msg = GoalStatus(status=status, goal=goal, reason=reason)
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = 'map'
        self.status_publisher.publish(msg)

    def give_up(self, reason):
        """The goal in force cannot be reached: say why once, and hold the robot."""
        if self.unreachable is not None:
            return
        self.unreachable = reason
        self.get_logger().error(f'goal unreachable: {reason}')
        self.publish_status(GoalStatus.UNREACHABLE, self.goal_message(), reason)

    def watch_goal(self):
        """The goal in danger for goal_blocked_timeout_s, or no progress: an honest end."""
        if self.pending_map is not None and time.monotonic() - self.pending_since > PENDING_MAP_WAIT_S:
            self.apply_local_map(self.pending_map)
        waiting, self.goal_waiting_for_clock = self.goal_waiting_for_clock, None
        if waiting is not None:
            self.on_goal_pose(waiting)
        if self.goal is None or self.unreachable is not None:
            return
        now = self.now_s()
        distance = self.obstacle_distance(self.goal)
        if distance <= self.settings.goals.safe_distance_m:
            self.blocked_since = now if self.blocked_since is None else self.blocked_since
            if now - self.blocked_since >= self.settings.goal_blocked_timeout_s:
                self.give_up(f'the goal ({self.goal[0]:.2f}, {self.goal[1]:.2f}) lies {distance:.2f} m from a '
                             f'known obstacle, inside the danger area (safe distance '
                             f'{self.settings.goals.safe_distance_m:g} m)')
                return
        else:
            self.blocked_since = None
        if self.gave_up_waiting_for_a_path(now):
            return
        if self.pose is not None and self.progress is not None:
            verdict = self.progress.verdict(now)
            if verdict:
                self.give_up(verdict)

    # --- plans ------------------------------------------------------------------------------------------
    def obstacle_points(self, alert_points, robot):
        settings = self.settings
        points = np.asarray(alert_points, dtype=float).reshape(-1, 2)
        if settings.use_landmarks and len(self.landmarks):
            near = self.landmarks[np.hypot(*(self.landmarks - robot).T) <= settings.landmark_radius]
            points = np.vstack([points, near])
        return points

    def publish_path(self, raw_xy, followed_xy, stamp):
        """The path to follow on /foql/path, the checkerboard's own on /foql/path_raw (same stamp)."""
        self.raw_path_publisher.publish(path_message(raw_xy, stamp))
        self.path_publisher.publish(path_message(followed_xy, stamp))

    def followed_path(self, result):
        """The path the robot follows: result's cell path, smoothed against the board's obstacle points
        unless path_smoothing is off; and a few words on what smoothing did for the log."""
        settings = self.settings
        if not settings.path_smoothing or len(result.path_xy) < 3:
            return result.path_xy, ''
        points = result.board.obstacle_points if result.board is not None else np.empty((0, 2))
        smoothed = smooth_path(result.path_xy, points, settings.planner.safe_distance_m, settings.corner_radius_m)
        return smoothed.path, (f'; smoothed to {smoothed.corners + 1} segments ({smoothed.rounded} corners '
                               f'rounded), {smoothed.length_m:.2f} m instead of {smoothed.raw_length_m:.2f} m')

    def run_plan(self, points, robot, goal, algorithm, stamp, seed):
        """plan() with this node's settings; returns (result, stats message)."""
        settings = self.settings
        result = plan(points, robot, goal, algorithm=algorithm, max_episodes=settings.max_episodes,
                      seed=seed, config=settings.planner)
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
        stamp = Time.from_msg(msg.header.stamp)
        if not msg.triggered or (self.answered is not None and stamp <= self.answered):
            return  # the latched alert that the current path already answers
        if self.goal is None or stamp < self.goal_stamp:
            self.get_logger().info('obstacle alert raised before the goal in force was accepted: ignored',
                                   throttle_duration_sec=5.0)
            return
        if self.unreachable is not None:
            return
        self.answered = stamp
        started = self.now_s()
        try:
            self.plan_for(msg)
        finally:
            if self.progress is not None:
                self.progress.planned(self.now_s() - started)

    def plan_for(self, alert):
        alert_robot = np.array([alert.robot_pose.position.x, alert.robot_pose.position.y])
        robot = np.asarray(self.pose[:2]) if self.pose is not None else alert_robot
        points = self.obstacle_points([[p.x, p.y] for p in alert.obstacle_points], robot)
        goal_distance = self.obstacle_distance(self.goal, points)
        if goal_distance <= self.settings.goals.safe_distance_m:
            self.give_up(f'the goal ({self.goal[0]:.2f}, {self.goal[1]:.2f}) lies {goal_distance:.2f} m from a '
                         f'known obstacle, inside the danger area (safe distance '
                         f'{self.settings.goals.safe_distance_m:g} m)')
            return
        for attempt in range(LEARNER_ATTEMPTS):
            try:
                result, stats = self.run_plan(points, robot, self.goal, self.settings.algorithm,
                                              alert.header.stamp, self.settings.seed + self.plans)
            except ValueError as error:
                self.give_up(f'the planner refused its input: {error}')
                return
            self.plans += 1
            self.stats_publisher.publish(stats)
            if result.success:
                self.no_path = None
                followed, smoothing = self.followed_path(result)
                self.publish_path(result.path_xy, followed, alert.header.stamp)
                self.route = followed
                self.progress.new_route(self.now_s())
                how = ('the shortest safe path' if result.algorithm == EXACT else
                       f'after {result.episodes_run} episodes (optimal from episode {result.episode_optimal})')
                self.get_logger().info(
                    f'{result.algorithm}: {result.path_steps}-step path to ({result.target_xy[0]:.2f}, '
                    f'{result.target_xy[1]:.2f}) {how} in {result.planning_time_ms:.1f} ms{smoothing}'
                    + (f'; {result.message}' if result.message else ''))
                return
            if result.unreachable:
                self.wait_for_a_path(f'no safe path: {result.message}')
                return
            self.get_logger().warn(f'attempt {attempt + 1} of {LEARNER_ATTEMPTS}: {result.message}')
        self.give_up(f'the {self.settings.algorithm} learner found no safe path in {LEARNER_ATTEMPTS} attempts '
                     f'(one exists on the board)')

    def wait_for_a_path(self, reason):
        """No safe path on this board: the way may be blocked by something that moves on (a person in the only
        gap). The robot stands (no path answers the alert), the monitor raises the alert again after its
        plan_timeout_s with what it sees then, and the goal is given up once no_path_timeout_s has passed
        without a path (watch_goal)."""
        now = self.now_s()
        since = now if self.no_path is None else self.no_path[0]
        self.no_path = (since, reason)
        if self.gave_up_waiting_for_a_path(now):
            return
        self.get_logger().warn(f'{reason}; the robot stands and plans again on the next alert, for up to '
                               f'{self.settings.no_path_timeout_s - (now - since):.1f} s more',
                               throttle_duration_sec=2.0)

    def gave_up_waiting_for_a_path(self, now):
        """Give the goal up if no plan has found a safe path for no_path_timeout_s; whether it was."""
        if self.no_path is None or now - self.no_path[0] < self.settings.no_path_timeout_s:
            return False
        self.give_up(f'no safe path for {now - self.no_path[0]:.1f} s (no_path_timeout_s = '
                     f'{self.settings.no_path_timeout_s:g} s): {self.no_path[1]}')
        return True

    def on_plan_request(self, request, response):
        algorithm = request.algorithm or self.settings.algorithm
        robot = np.array([request.start.position.x, request.start.position.y])
        goal = np.array([request.goal.x, request.goal.y])
        points = np.array([[p.x, p.y] for p in request.obstacles]).reshape(-1, 2)
        stamp = self.get_clock().now().to_msg()
        try:
            result, stats = self.run_plan(points, robot, goal, algorithm, stamp, self.settings.seed)
        except ValueError as error:
            response.success = False
            response.message = str(error)
            return response
        response.success = result.success
        response.message = result.message
        response.path = path_message(self.followed_path(result)[0] if result.success else result.path_xy, stamp)
        response.stats = stats
        return response


def main(args=None):
    return run_node(FoqlPlannerNode, 'foql_planner', args)


if __name__ == '__main__':
    sys.exit(main())
