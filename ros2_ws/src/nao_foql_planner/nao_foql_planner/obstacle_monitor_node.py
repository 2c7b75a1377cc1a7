"""ROS node `obstacle_monitor`: /scan + /slam/pose -> the local map (/foql/local_map) and /foql/alert.

The node owns the local obstacle map (local_map.py). Each scan is paired with
FastSLAM's pose for it (FastSLAM stamps /slam/pose with the scan's stamp), the
map is updated from the laser's pose, and the monitor (obstacle_monitor.py)
decides whether to raise an alert. Every scan checked is then announced on
/foql/monitor/checked (std_msgs/Header with the scan's stamp), right after
/foql/yield (whether the robot must stand for something moving in its way,
obstacle_monitor.py): the controller
walks only on poses whose scan the monitor has checked, so a monitor that lags
(or has died) holds the robot instead of letting it walk unwatched, and the
simulator's lockstep holds the world to the monitor's pace too. The map is published latched at
`map_publish_rate_hz` and right before every alert, so the planner plans on
what the alert saw; each map comes after its moving returns
(/foql/local_map/moving, sensor_msgs/PointCloud2 in map, the map's stamp),
which the planner leaves out of its goal checks.

Inputs that can be wrong: scans in a frame other than `laser_frame` and scans
older than or as old as the last one used (a second publisher, a replay) are
dropped with a throttled warning; two publishers on /scan are named once a
second. The monitor follows the goal in force on /foql/goal (the planner
validated it) for the direction "ahead", resets on a new one and holds while
the planner says the goal is unreachable; the planner and the controller judge
an alert by its stamp against the goal they pursue.
"""
import array
import collections
import math
import sys
import time
from dataclasses import dataclass, fields

import numpy as np
import rclpy
from geometry_msgs.msg import Point, PoseStamped, PoseWithCovarianceStamped
from std_msgs.msg import Header
from nao_foql_msgs.msg import GoalStatus, ObstacleAlert, Yield
from nav_msgs.msg import OccupancyGrid, Path
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.time import Time
from sensor_msgs.msg import LaserScan, PointCloud2

from nao_foql_planner import parameters
from nao_foql_planner.local_map import LocalMap, LocalMapConfig
from nao_foql_planner.obstacle_monitor import MonitorConfig, ObstacleMonitor
from nao_foql_planner.point_clouds import xy_cloud
from nao_foql_planner.publishers import publisher_names
from nao_foql_planner.qos import GOAL_STATUS_QOS, LATCHED
from nao_foql_planner.ros_main import run_node

PENDING_SCANS = 5           # scans waiting for their pose (FastSLAM answers each within a scan period)
PUBLISHER_CHECK_PERIOD_S = 1.0
UNNAMED_CHECKS = 3          # a publisher's node name may reach the graph after its endpoint: checks to wait for it
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'
UPDATE_TIMES_KEPT = 100_000  # map update durations kept for the figures logged at shutdown (~3 h of scans)

MAP_DESCRIPTIONS = {
    'resolution_m': 'local map cell size [m]',
    'size_m': 'side of the square rolling window [m]',
    'recentre_distance_m': 'the window re-centres on the robot when it is this far from its centre [m]',
    'mark_min_range_m': "returns nearer than this (the robot's footprint) are not marked [m]",
    'mark_max_range_m': 'returns farther than this are not marked [m]',
    'clear_max_range_m': 'beams clear free space up to this range [m]',
    'hit_log_odds': 'log-odds added to a cell by a return',
    'miss_log_odds': 'log-odds removed from a cell a beam crosses',
    'min_log_odds': 'lower clamp of a cell',
    'max_log_odds': 'upper clamp of a cell',
    'occupied_log_odds': 'cells at or above this are occupied',
    'free_log_odds': 'cells at or below this are free',
    'guard_cells': "cells around a scan's return that its own beams do not clear",
}


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _specs():
    monitor, local_map = MonitorConfig(), LocalMapConfig()
    specs = [
        parameters.Spec('trigger_distance', monitor.trigger_distance, 'd_ro threshold of the paper [m]',
                        runtime=True, low=0.01, high=10.0),
        parameters.Spec('safe_distance', monitor.safe_distance, 'danger radius: known obstacles trigger inside it '
                        'when walking [m]', runtime=True, low=0.01, high=10.0),
        parameters.Spec('min_beams', monitor.min_beams, 'map points needed to trigger', runtime=True,
                        low=1, high=1000),
        parameters.Spec('sector_half_angle_deg', math.degrees(monitor.sector_half_angle), 'returns within this '
                        'angle of the goal direction count [deg]', runtime=True, low=0.001, high=180.0),
        parameters.Spec('perception_radius', monitor.perception_radius, 'map points within this range go into '
                        'the alert [m]', runtime=True, low=0.01, high=20.0),
        parameters.Spec('same_obstacle_radius', monitor.same_obstacle_radius, 'a return this close to a reported '
                        'cell is a known obstacle [m]', runtime=True, low=0.001, high=5.0),
        parameters.Spec('path_clearance', monitor.path_clearance, 'map points closer than this to the rest of the '
                        'path ask for a new plan [m]', runtime=True, low=0.001, high=5.0),
        parameters.Spec('path_end_tolerance', monitor.path_end_tolerance, 'the path is finished this close to its '
                        'end [m]', runtime=True, low=0.001, high=5.0),
        parameters.Spec('plan_timeout_s', monitor.plan_timeout_s, 'an alert unanswered this long is raised again '
                        '[s]', runtime=True, low=0.1, high=600.0),
        parameters.Spec('min_replan_interval_s', monitor.min_replan_interval_s, 'a new alert (a replan) waits '
                        'this long after the last one: at most 1 / this replans per second [s]', runtime=True,
                        low=0.01, high=60.0),
        parameters.Spec('moved_in_scans', monitor.moved_in_scans, 'a return that moved into space the map had '
                        'seen free is a moving one for this many scans: it makes the robot yield instead of '
                        'starting a plan (3 s at 10 Hz)', runtime=True, low=1, high=100000),
        parameters.Spec('moving_apart_m', monitor.moving_apart_m, '... unless a return of the room lies this '
                        'close to it: the far side or the edge of a static object [m]', runtime=True, low=0.001,
                        high=5.0),
        parameters.Spec('yield_min_points', monitor.yield_min_points, 'moving returns in the way needed to yield '
                        '(walking past the paper\'s objects, their far sides gave up to 4 at once)', runtime=True,
                        low=1, high=10000),
        parameters.Spec('yield_distance_m', monitor.yield_distance_m, 'moving returns near the next this many '
                        'metres of the route make the robot stand until they have passed [m]', runtime=True,
                        low=0.01, high=10.0),
        parameters.Spec('yield_corridor_m', monitor.yield_corridor_m, '... when closer to the route than this '
                        '[m]', runtime=True, low=0.01, high=5.0),
        parameters.Spec('approach_corridor_m', monitor.approach_corridor_m, '... or closer than this and coming '
                        'closer [m]', runtime=True, low=0.01, high=5.0),
        parameters.Spec('approach_window_s', monitor.approach_window_s, 'coming closer: nearer than this long ago '
                        '[s] ...', runtime=True, low=0.01, high=10.0),
        parameters.Spec('approach_margin_m', monitor.approach_margin_m, '... by this much [m]', runtime=True,
                        low=0.001, high=5.0),
        parameters.Spec('yield_release_s', monitor.yield_release_s, 'the robot walks on once the way has been '
                        'clear of moving returns this long [s]', runtime=True, low=0.01, high=60.0),
        parameters.Spec('prediction_horizon_s', monitor.prediction_horizon_s, 'tracked moving bodies are '
                        'predicted this far ahead at constant velocity [s]', runtime=True, low=0.1, high=60.0),
        parameters.Spec('min_body_speed_m_s', monitor.min_body_speed_m_s, 'slower bodies are not predicted '
                        '[m/s]', runtime=True, low=0.001, high=5.0),
        parameters.Spec('walk_on_speed_m_s', monitor.walk_on_speed_m_s, 'the walk as predicted [m/s]',
                        runtime=True, low=0.001, high=2.0),
        parameters.Spec('stand_hit_m', monitor.stand_hit_m, 'standing is unsafe when a moving body is predicted '
                        'this close to the robot\'s centre [m] ...', runtime=True, low=0.001, high=5.0),
        parameters.Spec('walk_out_gain_m', monitor.walk_out_gain_m, '... and the robot walks on out of its way '
                        'when that keeps this much more [m]', runtime=True, low=0.001, high=5.0),
        parameters.Spec('near_release_s', monitor.near_release_s, 'a moving body this close now, a blind '
                        'scan, or walking on predicted into a moving body that standing keeps clear of, makes the '
                        'robot stand until this long after the last such scan [s]', runtime=True,
                        low=0.01, high=60.0),
        parameters.Spec('blind_usable_fraction', monitor.blind_usable_fraction, 'a scan with fewer of its beams '
                        'a return or free is blind (the laser may be inside a body): the robot stands',
                        runtime=True, low=0.0, high=1.0),
        parameters.Spec('pose_timeout', 0.5, 'a scan whose pose has not come within this is dropped [s]',
                        runtime=True, low=0.001, high=60.0),
        parameters.Spec('map_publish_rate_hz', 2.0, 'rate of /foql/local_map [Hz]', low=0.01, high=50.0),
        parameters.Spec('laser_frame', 'laser', 'frame_id of the scans this node reads'),
        parameters.Spec('laser_x', 0.0, 'base_link -> laser offset (urdf/nao.urdf) [m]', low=-10.0, high=10.0),
        parameters.Spec('laser_y', 0.0, 'base_link -> laser offset [m]', low=-10.0, high=10.0),
        parameters.Spec('laser_yaw', 0.0, 'base_link -> laser yaw [rad]', low=-math.pi, high=math.pi),
    ]
    for field in fields(LocalMapConfig):
        specs.append(parameters.Spec(f'map_{field.name}', getattr(local_map, field.name),
                                     MAP_DESCRIPTIONS[field.name]))
    return specs


SPECS = _specs()
MONITOR_FIELDS = [f.name for f in fields(MonitorConfig) if f.name != 'sector_half_angle']


@dataclass(frozen=True)
class Settings:
    """Everything the node's parameters set, validated as a whole (at start and on every change)."""
    monitor: MonitorConfig
    local_map: LocalMapConfig
    pose_timeout_s: float
    map_period_s: float
    laser_frame: str

    @classmethod
    def from_values(cls, values):
        monitor = MonitorConfig(sector_half_angle=math.radians(values['sector_half_angle_deg']),
                                **{name: values[name] for name in MONITOR_FIELDS})
        local_map = LocalMapConfig(**{f.name: values[f'map_{f.name}'] for f in fields(LocalMapConfig)})
        if not values['laser_frame']:
            raise ValueError('laser_frame must not be empty')
        return cls(monitor=monitor, local_map=local_map, pose_timeout_s=float(values['pose_timeout']),
                   map_period_s=1.0 / values['map_publish_rate_hz'], laser_frame=values['laser_frame'])


class ObstacleMonitorNode(Node):
    def __init__(self):
        super().__init__('obstacle_monitor')
        self.settings = Settings.from_values(parameters.declare(self, SPECS))
        parameters.watch(self, SPECS, Settings.from_values, self.apply_settings)
        self.local_map = LocalMap(self.settings.local_map)
        self.monitor = ObstacleMonitor(self.local_map, self.settings.monitor)
        self.pending = []           # scans waiting for the pose FastSLAM computes for them
        self.update_ms = collections.deque(maxlen=UPDATE_TIMES_KEPT)
        self.last_scan_stamp = None
        self.pose = None
        self.goal = None
        self.goal_stamp = None
        self.path_stamp = None
        self.early_path = None  # a plan received before any goal (its /foql/goal delayed)
        self.alert_stamp = None  # of the last alert published
        self.unnamed_checks = 0  # publisher checks that found a second /scan publisher without its node name
        self.publisher = self.create_publisher(ObstacleAlert, '/foql/alert', LATCHED)
        self.map_publisher = self.create_publisher(OccupancyGrid, '/foql/local_map', LATCHED)
        self.moving_publisher = self.create_publisher(PointCloud2, '/foql/local_map/moving', LATCHED)
        self.checked_publisher = self.create_publisher(Header, '/foql/monitor/checked', 10)
        self.yield_publisher = self.create_publisher(Yield, '/foql/yield', 10)
        self.yield_state = 'clear'
        self.create_subscription(LaserScan, '/scan', self.on_scan, qos_profile_sensor_data)
        self.create_subscription(PoseWithCovarianceStamped, '/slam/pose', self.on_pose, 10)
        self.create_subscription(Path, '/foql/path', self.on_path, LATCHED)
        self.create_subscription(PoseStamped, '/foql/goal', self.on_goal, LATCHED)
        self.create_subscription(GoalStatus, '/foql/goal_status', self.on_goal_status, GOAL_STATUS_QOS)
        self.create_timer(self.settings.map_period_s, self.publish_map)
        self.create_timer(PUBLISHER_CHECK_PERIOD_S, self.check_scan_publishers)

    def apply_settings(self, settings, changed):
        self.settings = settings
        self.monitor.config = settings.monitor
        self.get_logger().info(f'parameters changed ({", ".join(changed)}): applied from the next scan')

    def check_scan_publishers(self):
        publishers = self.get_publishers_info_by_topic('/scan')
        if len(publishers) > 1:
            if any(p.node_name == UNKNOWN_NODE for p in publishers) and self.unnamed_checks < UNNAMED_CHECKS:
                self.unnamed_checks += 1  # name them once the graph knows their nodes (or after a few checks)
                return
            self.unnamed_checks = 0
            self.get_logger().warn(f'{len(publishers)} publishers on /scan ({publisher_names(publishers)}): scans '
                                   f'out of order are dropped, but a second source of returns makes the map and '
                                   f'the alerts unreliable', throttle_duration_sec=10.0)

    # --- goal and plan --------------------------------------------------------------------------------
    def on_goal(self, msg):
        goal = (msg.pose.position.x, msg.pose.position.y)
        if msg.header.frame_id != 'map' or not all(math.isfinite(v) for v in goal):
            self.get_logger().error(f'/foql/goal must be finite and in frame "map": ignored')
            return
        stamp = Time.from_msg(msg.header.stamp)
        if self.goal_stamp is not None and stamp <= self.goal_stamp:
            return  # the goal in force delivered again (a latched replay), or an older one arriving late
        self.goal, self.goal_stamp = goal, stamp
        if self.alert_stamp is not None and self.alert_stamp >= stamp:
            # Stamps say which goal a message is for: an alert stamped after the goal is the goal's own in
            # every node (the planner plans it for this goal), so its plan and known obstacles stay.
            self.get_logger().info(f'goal ({goal[0]:.2f}, {goal[1]:.2f}) in force: it is older than the last '
                                   f'alert, which stays its own')
        else:
            self.monitor.new_goal()
            self.get_logger().info(f'goal ({goal[0]:.2f}, {goal[1]:.2f}) in force: plan cancelled, walking')
        early, self.early_path = self.early_path, None
        if early is not None:
            self.on_path(early)

    def on_goal_status(self, msg):
        if msg.status == GoalStatus.UNREACHABLE and self.goal_stamp is not None \
                and Time.from_msg(msg.goal.header.stamp) == self.goal_stamp:
            self.monitor.hold()
            self.get_logger().info('the goal is unreachable: no alerts until a new goal')

    def on_path(self, msg):
        stamp = Time.from_msg(msg.header.stamp)
        if self.goal_stamp is None:
            self.early_path = msg
            self.get_logger().info('a plan came before any goal: it waits for the goal (on its way from the '
                                   'planner)')
            return
        if stamp < self.goal_stamp or (self.path_stamp is not None and stamp < self.path_stamp):
            return  # for an older goal, or an older plan arriving late
        self.path_stamp = stamp
        self.monitor.path_received([[p.pose.position.x, p.pose.position.y] for p in msg.poses])

    # --- scans and poses --------------------------------------------------------------------------------
    def on_scan(self, msg):
        stamp = Time.from_msg(msg.header.stamp)
        if msg.header.frame_id != self.settings.laser_frame:
            self.get_logger().warn(f'/scan in frame "{msg.header.frame_id}", expected '
                                   f'"{self.settings.laser_frame}": dropped', throttle_duration_sec=5.0)
            return
        newest = self.pending[-1][0] if self.pending else self.last_scan_stamp
        if newest is not None and stamp <= newest:
            self.get_logger().warn(f'/scan stamped {stamp.nanoseconds * 1e-9:.3f} s, not after the last one '
                                   f'({newest.nanoseconds * 1e-9:.3f} s): dropped (a second publisher, or a '
                                   f'replay?)', throttle_duration_sec=5.0)
            return
        self.pending = (self.pending + [(stamp, msg)])[-PENDING_SCANS:]

    def on_pose(self, msg):
        pose = msg.pose.pose
        values = (pose.position.x, pose.position.y, yaw_of(pose.orientation))
        if not all(math.isfinite(v) for v in values):
            self.get_logger().warn(f'/slam/pose with a non-finite value {values} ignored', throttle_duration_sec=5.0)
            return
        self.pose = values
        if self.monitor.pose_update(values[:2]):
            self.get_logger().info('avoidance path finished: obstacles ahead may trigger again')
        stamp = Time.from_msg(msg.header.stamp)
        timeout = rclpy.duration.Duration(seconds=self.settings.pose_timeout_s)
        while self.pending and self.pending[0][0] <= stamp:
            scan_stamp, scan = self.pending.pop(0)
            if stamp - scan_stamp > timeout:
                self.get_logger().warn(f'no /slam/pose within {self.settings.pose_timeout_s:g} s of a scan: '
                                       'scan dropped', throttle_duration_sec=5.0)
                continue
            self.use_scan(scan, scan_stamp, values)

    def use_scan(self, msg, stamp, pose):
        self.last_scan_stamp = stamp
        config = self.settings.monitor
        began = time.perf_counter()
        self.local_map.update(msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max,
                              config.laser_pose(pose))
        self.update_ms.append((time.perf_counter() - began) * 1e3)
        # The goal only says where "ahead" is (else the heading): the planner and the controller may have a
        # goal this node has not received yet (as fast as possible, /foql/goal once reached it 0.4 s after
        # the controller, 0.3 m of walking), so the monitor never waits for it to watch the way.
        alert = self.monitor.update(pose, self.goal, stamp.nanoseconds * 1e-9)
        if self.monitor.deferred:
            self.get_logger().info(self.monitor.deferred, throttle_duration_sec=2.0)
        if alert is not None:
            self.publish_alert(alert, msg.header.stamp, pose)
        self.publish_yield(self.monitor.yielding or self.monitor.walking_out, msg.header.stamp)
        self.checked_publisher.publish(Header(stamp=msg.header.stamp, frame_id='map'))

    def publish_yield(self, decision, stamp):
        """/foql/yield for this scan, before it is announced as checked (the controller walks on checked
        scans): a decision of the monitor's (a yield, or walking out of a body's way with moving returns in
        it: yielding false, its reason said) or none; a log line when the robot starts and stops either."""
        out = Yield(yielding=decision is not None and decision.yielding,
                    points_in_way=0 if decision is None else decision.points_in_way,
                    closest_m=math.inf if decision is None else decision.closest_m,
                    reason='' if decision is None else decision.reason)
        out.header.stamp = stamp
        out.header.frame_id = 'map'
        self.yield_publisher.publish(out)
        state = 'clear' if decision is None else ('yielding' if decision.yielding else 'walking out')
        if state != self.yield_state:
            self.get_logger().info({'yielding': f'yielding: {out.reason}', 'walking out': out.reason,
                                    'clear': 'the way is clear of moving returns: walking on'}[state])
        self.yield_state = state

    def publish_alert(self, alert, stamp, pose):
        self.publish_map()
        out = ObstacleAlert()
        out.header.stamp = stamp
        out.header.frame_id = 'map'
        out.d_ro = alert.d_ro
        out.triggered = True
        out.beams_in_range = alert.beams_in_range
        out.robot_pose.position.x, out.robot_pose.position.y = pose[0], pose[1]
        out.robot_pose.orientation.z = math.sin(pose[2] / 2.0)
        out.robot_pose.orientation.w = math.cos(pose[2] / 2.0)
        out.obstacle_points = [Point(x=float(x), y=float(y)) for x, y in alert.obstacle_points]
        self.publisher.publish(out)
        self.alert_stamp = Time.from_msg(stamp)
        self.get_logger().info(f'obstacle alert: {alert.reason}, d_ro={alert.d_ro:.3f} m at ({pose[0]:.2f}, '
                               f'{pose[1]:.2f}), {len(out.obstacle_points)} obstacle points')

    def destroy_node(self):
        """Say what the map updates cost in this run (the mission bench reads this line)."""
        if self.update_ms:
            p50, p99 = np.percentile(self.update_ms, [50, 99])
            self.get_logger().info(f'map updates: {len(self.update_ms)}, p50 {p50:.3f} ms, p99 {p99:.3f} ms')
        return super().destroy_node()

    def publish_map(self):
        """/foql/local_map, and first the moving returns in it on /foql/local_map/moving with the same stamp
        (the planner pairs the two by stamp and leaves those cells out of its goal checks)."""
        grid = OccupancyGrid()
        grid.header.stamp = self.get_clock().now().to_msg()
        grid.header.frame_id = 'map'
        self.moving_publisher.publish(xy_cloud(self.monitor.moving_in_window(), grid.header))
        grid.info.map_load_time = grid.header.stamp
        grid.info.resolution = float(self.local_map.resolution_m)
        grid.info.height, grid.info.width = self.local_map.shape
        grid.info.origin.position.x, grid.info.origin.position.y = map(float, self.local_map.origin_xy)
        grid.info.origin.orientation.w = 1.0
        grid.data = array.array('b', self.local_map.occupancy_grid().tobytes())
        self.map_publisher.publish(grid)


def warm_up_local_map():
    """Compile the map's numba loop (or load it from numba's cache) before the node joins the graph.

    A first compile takes 1-3 s on an idle 2-core machine and far longer under load; paid on the first
    scan, it once held every alert back while the robot walked on (the safety stop caught it).
    """
    LocalMap(LocalMapConfig()).update([math.inf], 0.0, 0.01, 0.02, 5.6, (0.0, 0.0, 0.0))


def main(args=None):
    warm_up_local_map()
    return run_node(ObstacleMonitorNode, 'obstacle_monitor', args)


if __name__ == '__main__':
    sys.exit(main())
