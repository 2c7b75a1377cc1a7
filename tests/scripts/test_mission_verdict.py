"""bringup's verdict (scripts/mission_monitor.py): truth over belief, at its tolerances."""
import math

import numpy as np

import pytest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nao_foql_msgs.msg import GoalStatus, SimStatus, TrackingError
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy

from mission_monitor import (EXIT_COLLISION, EXIT_DISAGREEMENT, EXIT_REACHED, EXIT_UNREACHABLE, GOAL_TOLERANCE_M,
                             LOST_DURATION_S, LOST_TOLERANCE_M, MissionMonitor)
from nao_foql_sim.scenario import load_scenario


class FakeNode:
    """Collects the monitor's callbacks by topic instead of subscribing."""

    def __init__(self):
        self.callbacks = {}
        self.qos = {}

    def create_subscription(self, _type, topic, callback, qos):
        self.callbacks[topic] = callback
        self.qos[topic] = qos


def stamped(msg, t):
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9))
    return msg


class Mission:
    def __init__(self):
        self.node = FakeNode()
        self.monitor = MissionMonitor(self.node, load_scenario('paper_two_obstacles'))

    def send(self, topic, msg):
        self.node.callbacks[topic](msg)

    def goal(self, x, y, t=1.0):
        msg = stamped(PoseStamped(), t)
        msg.header.frame_id = 'map'
        msg.pose.position.x, msg.pose.position.y = x, y
        self.send('/foql/goal', msg)
        return msg

    def truth(self, x, y, t):
        msg = stamped(Odometry(), t)
        msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
        msg.pose.pose.orientation.w = 1.0
        self.send('/sim/ground_truth', msg)

    def belief(self, x, y, t):
        msg = stamped(PoseWithCovarianceStamped(), t)
        msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
        msg.pose.pose.orientation.w = 1.0
        self.send('/slam/pose', msg)

    def controller_reached(self, gx, gy):
        msg = TrackingError(goal_reached=True)
        msg.goal.x, msg.goal.y = gx, gy
        self.send('/fpi/error', msg)

    def collisions(self, count):
        self.send('/sim/status', SimStatus(collisions=count, sim_time=10.0))


@pytest.fixture
def mission():
    return Mission()


def test_a_burst_of_goal_decisions_is_kept_and_counted(mission):
    """Five bad goals within 20 ms: a depth-1 subscription lost one in a fault-suite run."""
    qos = mission.node.qos['/foql/goal_status']
    assert qos.depth >= 10 and qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
    mission.goal(2.0, 0.0)
    for reason in ('non-finite', 'too far', 'frame'):
        mission.send('/foql/goal_status', GoalStatus(status=GoalStatus.REJECTED, reason=reason))
    assert mission.monitor.goal_rejections == ['non-finite', 'too far', 'frame']


def test_nothing_is_decided_while_the_robot_walks(mission):
    mission.goal(2.0, 0.0)
    mission.truth(1.0, 0.0, 5.0)
    mission.belief(1.0, 0.0, 5.0)
    assert mission.monitor.outcome() is None
    assert not mission.monitor.reached_goal


def test_reached_when_belief_and_truth_agree_within_the_tolerance(mission):
    mission.goal(2.0, 0.0)
    mission.truth(2.0, GOAL_TOLERANCE_M, 30.0)  # exactly at the tolerance (the very float)
    mission.belief(2.0, 0.0, 30.0)
    mission.controller_reached(2.0, 0.0)
    code, line = mission.monitor.outcome()
    assert code == EXIT_REACHED and line.startswith('goal reached:')
    summary = mission.monitor.summary(1.0)
    assert summary['reached_goal'] and summary['verdict_source'] == 'ground_truth'
    assert summary['final_goal_error_m'] == pytest.approx(GOAL_TOLERANCE_M)


def test_belief_at_the_goal_with_the_robot_elsewhere_is_a_disagreement(mission):
    mission.goal(2.0, 0.0)
    mission.truth(2.0 - GOAL_TOLERANCE_M - 0.001, 0.0, 30.0)
    mission.belief(2.0, 0.0, 30.0)
    mission.controller_reached(2.0, 0.0)
    code, line = mission.monitor.outcome()
    assert code == EXIT_DISAGREEMENT and 'believes it reached the goal' in line and '0.15' in line
    summary = mission.monitor.summary(1.0)
    assert not summary['reached_goal'] and summary['belief_reached_goal']


def test_a_goal_reached_for_an_older_goal_does_not_count(mission):
    mission.goal(2.0, 0.0)
    mission.truth(2.0, 0.0, 30.0)
    mission.controller_reached(2.0, 0.0)
    mission.goal(0.0, 1.0, t=31.0)  # the user sent a new goal
    assert mission.monitor.outcome() is None
    mission.controller_reached(2.0, 0.0)  # a late message about the old one
    assert mission.monitor.outcome() is None


def test_collisions_turn_an_arrival_into_its_own_outcome(mission):
    mission.goal(2.0, 0.0)
    mission.truth(2.0, 0.0, 30.0)
    mission.controller_reached(2.0, 0.0)
    mission.collisions(3)
    code, line = mission.monitor.outcome()
    assert code == EXIT_COLLISION and '3 collision' in line


def test_a_lost_estimate_ends_the_run_after_the_stated_time(mission):
    mission.goal(2.0, 0.0)
    for k in range(40):
        t = 10.0 + 0.1 * k
        mission.truth(1.0, 0.0, t)
        mission.belief(1.0 + LOST_TOLERANCE_M + 0.01, 0.0, t)
        if t - 10.0 < LOST_DURATION_S - 1e-9:
            assert mission.monitor.outcome() is None, t
    code, line = mission.monitor.outcome()
    assert code == EXIT_DISAGREEMENT and 'pose estimate stayed' in line


def test_an_estimate_within_the_tolerance_is_not_lost(mission):
    mission.goal(2.0, 0.0)
    for k in range(40):
        mission.truth(1.0, 0.0, 10.0 + 0.1 * k)
        mission.belief(1.0 + LOST_TOLERANCE_M, 0.0, 10.0 + 0.1 * k)
    assert mission.monitor.outcome() is None


def test_unreachable_for_the_goal_in_force_ends_with_the_planners_reason(mission):
    goal = mission.goal(2.0, 0.0)
    mission.send('/foql/goal_status', GoalStatus(status=GoalStatus.UNREACHABLE, goal=goal, reason='enclosed'))
    assert mission.monitor.outcome() == (EXIT_UNREACHABLE, 'goal unreachable: enclosed')


def test_unreachable_for_an_older_goal_is_ignored(mission):
    old = mission.goal(2.0, 0.0, t=1.0)
    mission.goal(1.0, 0.0, t=2.0)
    mission.send('/foql/goal_status', GoalStatus(status=GoalStatus.UNREACHABLE, goal=old, reason='old'))
    assert mission.monitor.outcome() is None


def test_a_rejected_first_goal_ends_the_run_but_a_rejected_later_one_does_not(mission):
    mission.send('/foql/goal_status', GoalStatus(status=GoalStatus.REJECTED, reason='frame "odom"'))
    assert mission.monitor.outcome() == (EXIT_UNREACHABLE, 'goal rejected: frame "odom"')
    mission.goal(2.0, 0.0)
    mission.send('/foql/goal_status', GoalStatus(status=GoalStatus.REJECTED, reason='inside the box'))
    assert mission.monitor.outcome() is None
    assert mission.monitor.summary(1.0)['goal_rejections'] == ['frame "odom"', 'inside the box']


def test_on_a_real_robot_the_verdict_is_the_robots_belief(mission):
    mission.goal(2.0, 0.0)
    mission.belief(2.0, 0.0, 30.0)
    mission.controller_reached(2.0, 0.0)
    code, line = mission.monitor.outcome()
    assert code == EXIT_REACHED and "robot's own estimate" in line
    summary = mission.monitor.summary(1.0)
    assert summary['verdict_source'] == 'belief' and summary['final_goal_error_m'] is None
    assert math.isclose(summary['final_goal_error_belief_m'], 0.0)


def test_alert_to_path_runs_from_the_alerts_publication_to_its_paths_reception_in_either_order():
    """The path answers the alert with the same stamp; the latency uses DDS's timestamps, so a path taken
    before its alert (two topics, either order in bringup's executor) is measured, and other paths are not."""
    from nao_foql_msgs.msg import ObstacleAlert
    from nav_msgs.msg import Path
    mission = Mission()
    alert, path = stamped(ObstacleAlert(triggered=True), 3.2), stamped(Path(), 3.2)
    mission.node.callbacks['/foql/path'](stamped(Path(), 2.0), {'received_timestamp': 9_000_000_000})
    mission.node.callbacks['/foql/alert'](alert, {'source_timestamp': 10_000_000_000})
    mission.node.callbacks['/foql/path'](path, {'received_timestamp': 10_012_500_000})
    mission.node.callbacks['/foql/path'](path, {'received_timestamp': 10_900_000_000})  # a repeat: counted once
    later_alert, its_path = stamped(ObstacleAlert(triggered=True), 7.0), stamped(Path(), 7.0)
    mission.node.callbacks['/foql/path'](its_path, {'received_timestamp': 20_030_000_000})  # ahead of its alert
    mission.node.callbacks['/foql/alert'](later_alert, {'source_timestamp': 20_000_000_000})
    assert mission.monitor.alert_to_path_ms == [pytest.approx(12.5), pytest.approx(30.0)]


def test_the_walked_length_is_the_true_path_per_footstep_without_the_motion_noise(mission):
    """A 1 m walk at 0.1 m/s whose truth jitters 2 mm across at every 20 ms step: 1 m, not 1.9 m; before the
    goal's acceptance nothing counts."""
    mission.truth(-0.5, 0.0, 0.5)                  # before the goal: not walked for it
    mission.goal(1.0, 0.0, t=1.0)
    for k in range(501):
        t = 1.0 + 0.02 * k
        mission.truth(0.1 * (t - 1.0), 0.002 * (-1) ** k, t)
    assert mission.monitor.walked_length() == pytest.approx(1.0, abs=0.01)


def test_the_clearance_is_to_moving_obstacles_where_they_were_when_the_pose_was_taken():
    """person_crossing: the truth clearance uses the obstacles' clock (SimStatus.obstacle_clock_start)."""
    from nao_foql_sim.scenario import load_scenario as load
    mission = Mission()
    mission.monitor = MissionMonitor(mission.node, load('person_crossing'))
    scenario = mission.monitor.scenario
    moving = next(o for o in scenario.obstacles if o.motion is not None)
    start = np.array(moving.motion.waypoints[0])
    # A pose right beside the walker's first waypoint: at obstacle time 0 it is 0.05 m from its surface; 2 s
    # after its start delay the walker is 0.6 m further on.
    beside = start + np.array([moving.radius + 0.05, 0.0])
    status = SimStatus(collisions=0, collisions_hit_standing=0, sim_time=200.0, obstacle_clock_start=10.0)
    mission.send('/sim/status', status)
    mission.truth(*mission.monitor.world_to_map(beside[None])[0], 10.0)
    assert mission.monitor.min_clearance() == pytest.approx(0.05, abs=1e-6)
    mission.monitor.true_path[:] = []
    mission.truth(*mission.monitor.world_to_map(beside[None])[0], 10.0 + moving.motion.start_delay + 2.0)
    assert mission.monitor.min_clearance() > 0.05 + 0.3


def test_the_clearance_to_moving_obstacles_counts_only_poses_the_robot_walked_to():
    """Issue 12's measure: a walker passing a robot that stands does not count; one the robot walks past does,
    and the static poles do not count in it at all."""
    from nao_foql_sim.scenario import load_scenario as load
    mission = Mission()
    mission.monitor = MissionMonitor(mission.node, load('person_crossing'))
    moving = next(o for o in mission.monitor.scenario.obstacles if o.motion is not None)
    start = np.array(moving.motion.waypoints[0])
    mission.send('/sim/status', SimStatus(collisions=0, collisions_hit_standing=0, sim_time=200.0,
                                          obstacle_clock_start=10.0))
    beside = mission.monitor.world_to_map((start + [moving.radius + 0.05, 0.0])[None])[0]
    for k in range(5):                           # standing 0.05 m from the waiting walker: not counted
        mission.truth(beside[0], beside[1], 10.0 + 0.1 * k)
    assert mission.monitor.min_clearance_to_moving_while_moving() is None
    assert mission.monitor.min_clearance() == pytest.approx(0.05, abs=1e-6)
    # now walking away from it at 0.1 m/s (0.01 m per 0.1 s: over 0.02 m/s)
    for k in range(1, 4):
        mission.truth(beside[0] + 0.01 * k, beside[1], 10.4 + 0.1 * k)
    assert mission.monitor.min_clearance_to_moving_while_moving() == pytest.approx(0.06, abs=1e-6)
    # creeping at 0.01 m/s: standing
    mission.monitor.true_path[:] = []
    for k in range(5):
        mission.truth(beside[0] + 0.001 * k, beside[1], 10.0 + 0.1 * k)
    assert mission.monitor.min_clearance_to_moving_while_moving() is None


def test_the_report_draws_moving_obstacle_tracks_from_sim_obstacles(tmp_path):
    from visualization_msgs.msg import Marker, MarkerArray
    from nao_foql_sim.scenario import load_scenario as load
    mission = Mission()
    mission.monitor = MissionMonitor(mission.node, load('person_crossing'))
    for k in range(30):
        t = 1.0 + 0.1 * k
        marker = stamped(Marker(), t)
        marker.header.frame_id = 'map'
        marker.id = 3
        marker.pose.position.x, marker.pose.position.y = 1.5, -1.0 + 0.03 * k
        marker.scale.x = marker.scale.y = 0.5
        mission.send('/sim/obstacles', MarkerArray(markers=[marker]))
        mission.truth(0.1 * k, 0.0, t)
    other_frame = stamped(Marker(), 5.0)
    other_frame.header.frame_id = 'odom'
    mission.send('/sim/obstacles', MarkerArray(markers=[other_frame]))  # not the frame of the truth: not drawn
    track = mission.monitor.obstacle_tracks[3]
    assert len(mission.monitor.obstacle_tracks) == 1 and len(track) == 30
    assert track[-1][1:] == pytest.approx((1.5, -1.0 + 0.03 * 29, 0.25))
    mission.monitor.render_report(tmp_path / 'report.png')
    assert (tmp_path / 'report.png').stat().st_size > 10_000
