#!/usr/bin/env python3
"""Replay a recorded mission (bringup.py --record) into the obstacle monitor's library, scan by scan.

A mission is not repeatable (a seed does not repeat its run: the nodes' timing differs), so a bad run is
understood from its recording. This feeds the recording's /scan, /slam/pose, /foql/goal, /foql/path and
/foql/goal_status to a LocalMap and an ObstacleMonitor as obstacle_monitor_node does (each scan with the
first pose stamped at or after it, the parameters of the shipped config/obstacle_monitor.yaml, `--set`
to change one), and prints for each scan in [--from, --to] the monitor's decision next to the one the
recording holds (/foql/yield), the tracked bodies, and, from a simulator's recording, the true distance
from the robot's centre to the nearest moving body's surface and its bearing from the robot's heading.

The recorded /foql/alert messages drive the monitor's state (awaiting a plan, following it): the replay's
own alerts are printed ("would alert"), but the plans in the recording answer the live alerts only, so a
replay that followed its own alerts would await plans that never come. Code changed since the recording
(another rule) shows as decisions that differ from the recorded ones: the summary counts them.

    .venv/bin/python scripts/replay_monitor.py runs/rec.mcap --from 27 --to 31.5
"""
import argparse
import bisect
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

from venv_bootstrap import ensure_venv

ensure_venv()

import numpy as np  # noqa: E402  (after the switch to .venv)
import yaml  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from nao_foql_msgs.msg import GoalStatus  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402

from nao_foql_planner.local_map import LocalMap  # noqa: E402
from nao_foql_planner.obstacle_monitor import ObstacleMonitor  # noqa: E402
from nao_foql_planner.obstacle_monitor_node import SPECS, Settings, yaw_of  # noqa: E402
from rosgraph_types import message_class  # noqa: E402

CONFIG = Path(__file__).resolve().parents[1] / 'ros2_ws/src/nao_foql_planner/config/obstacle_monitor.yaml'
TOPICS = ('/scan', '/slam/pose', '/foql/goal', '/foql/path', '/foql/goal_status', '/foql/alert', '/foql/yield',
          '/sim/ground_truth', '/sim/obstacles')
SPHERE, CYLINDER = 2, 3   # visualization_msgs/Marker types; the simulator draws the others as boxes


@dataclass
class Row:
    """One replayed scan."""
    t: float
    decision: str                # 'yield', 'walk out' or '' (walk on): the replay's
    recorded: str | None         # the same from the recording's /foql/yield for this scan (None: none recorded)
    reason: str
    alert: str | None            # the replay's own alert, if it would raise one
    bodies: list = field(default_factory=list)   # (track id, centroid, velocity or None, returns, age [s])
    true_gap_m: float | None = None      # robot centre to the nearest moving body's surface (simulator)
    true_bearing_deg: float | None = None  # ... and its bearing from the robot's heading


def stamp_s(header):
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def settings(changes=()):
    """The node's settings: the defaults, the shipped YAML, then `name=value` changes."""
    values = {spec.name: spec.default for spec in SPECS}
    values.update(yaml.safe_load(CONFIG.read_text())['obstacle_monitor']['ros__parameters'])
    for change in changes:
        name, _, text = change.partition('=')
        if name not in values:
            raise SystemExit(f'replay_monitor: no parameter {name!r} (obstacle_monitor has {sorted(values)})')
        values[name] = type(values[name])(yaml.safe_load(text))
    return Settings.from_values(values)


def read(path):
    """The recording's messages on TOPICS, in the order they were logged."""
    messages = []
    with open(path, 'rb') as stream:
        for schema, channel, message in make_reader(stream).iter_messages(topics=list(TOPICS)):
            messages.append((message.log_time, channel.topic,
                             deserialize_message(message.data, message_class(schema.name))))
    messages.sort(key=lambda entry: entry[0])
    return messages


def rounded(vector):
    return tuple(round(float(v), 2) for v in vector)


def decision_of(yielding, reason):
    return 'yield' if yielding else ('walk out' if reason else '')


class Truth:
    """The simulator's ground truth: where the robot and the moving bodies were (empty for a real NAO)."""

    def __init__(self, messages):
        self.poses = [(stamp_s(m.header), m.pose.pose) for _, topic, m in messages if topic == '/sim/ground_truth']
        self.times = [t for t, _ in self.poses]
        self.bodies = {}

    def observe(self, markers):
        for marker in markers.markers:
            self.bodies[marker.id] = marker

    def gap(self, t):
        """(distance from the robot's centre to the nearest moving body's surface, its bearing) at t."""
        if not self.poses or not self.bodies:
            return None, None
        pose = self.poses[min(bisect.bisect_left(self.times, t), len(self.poses) - 1)][1]
        x, y, yaw = pose.position.x, pose.position.y, yaw_of(pose.orientation)
        best = (math.inf, None)
        for marker in self.bodies.values():   # /sim/obstacles holds the moving ones only
            bx, by = marker.pose.position.x, marker.pose.position.y
            if marker.type in (SPHERE, CYLINDER):
                gap = math.hypot(bx - x, by - y) - marker.scale.x / 2
            else:   # a box: the distance to its rectangle
                c, s = math.cos(yaw_of(marker.pose.orientation)), math.sin(yaw_of(marker.pose.orientation))
                lx, ly = c * (x - bx) + s * (y - by), -s * (x - bx) + c * (y - by)
                ox, oy = abs(lx) - marker.scale.x / 2, abs(ly) - marker.scale.y / 2
                gap = math.hypot(max(ox, 0.0), max(oy, 0.0)) + min(max(ox, oy), 0.0)
            bearing = math.degrees(math.remainder(math.atan2(by - y, bx - x) - yaw, 2 * math.pi))
            best = min(best, (gap, bearing), key=lambda pair: pair[0])
        return best if best[1] is not None else (None, None)


def replay(path, node_settings):
    """Yields a Row per scan the node would have used (paired with a pose within pose_timeout_s)."""
    messages = read(path)
    truth = Truth(messages)
    recorded = {round(stamp_s(m.header), 6): decision_of(m.yielding, m.reason)
                for _, topic, m in messages if topic == '/foql/yield'}
    config = node_settings.monitor
    local_map = LocalMap(node_settings.local_map)
    monitor = ObstacleMonitor(local_map, config)
    raise_alert = monitor._raise
    monitor._raise = lambda pose, t, alert: alert      # the recording's alerts set the state (module docstring)
    goal = goal_stamp = path_stamp = early_path = last_pose = None
    pending = []

    def follow(msg):
        nonlocal path_stamp
        stamp = stamp_s(msg.header)
        if stamp < goal_stamp or (path_stamp is not None and stamp < path_stamp):
            return
        path_stamp = stamp
        monitor.path_received([[p.pose.position.x, p.pose.position.y] for p in msg.poses])

    for _, topic, msg in messages:
        if topic == '/sim/obstacles':
            truth.observe(msg)
        elif topic == '/foql/goal':
            stamp = stamp_s(msg.header)
            if goal_stamp is None or stamp > goal_stamp:
                goal, goal_stamp = (msg.pose.position.x, msg.pose.position.y), stamp
                monitor.new_goal()
                if early_path is not None:
                    follow(early_path)
                    early_path = None
        elif topic == '/foql/path':
            if goal_stamp is None:
                early_path = msg
            else:
                follow(msg)
        elif topic == '/foql/goal_status':
            if msg.status == GoalStatus.UNREACHABLE and goal_stamp is not None and stamp_s(msg.goal.header) == goal_stamp:
                monitor.hold()
        elif topic == '/foql/alert' and last_pose is not None:
            raise_alert(last_pose, stamp_s(msg.header), None)
        elif topic == '/scan':
            pending.append((stamp_s(msg.header), msg))
        elif topic == '/slam/pose':
            p = msg.pose.pose
            pose = (p.position.x, p.position.y, yaw_of(p.orientation))
            if not all(math.isfinite(v) for v in pose):
                continue
            last_pose = pose
            monitor.pose_update(np.asarray(pose[:2]))
            stamp = stamp_s(msg.header)
            while pending and pending[0][0] <= stamp:
                t, scan = pending.pop(0)
                if stamp - t > node_settings.pose_timeout_s:
                    continue
                local_map.update(scan.ranges, scan.angle_min, scan.angle_increment, scan.range_min,
                                 scan.range_max, config.laser_pose(pose))
                alert = monitor.update(pose, goal, t)
                chosen = monitor.yielding or monitor.walking_out
                gap, bearing = truth.gap(t)
                yield Row(t=t, decision=decision_of(chosen is not None and chosen.yielding,
                                                    '' if chosen is None else chosen.reason),
                          recorded=recorded.get(round(t, 6)), reason='' if chosen is None else chosen.reason,
                          alert=None if alert is None else alert.reason,
                          bodies=[(b.track_id, rounded(b.centroid), None if b.velocity is None else rounded(b.velocity),
                                   len(b.points), round(t - b.last_seen, 2)) for b in monitor.bodies.bodies],
                          true_gap_m=gap, true_bearing_deg=bearing)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('recording', type=Path, help='the MCAP file bringup.py --record wrote')
    parser.add_argument('--from', dest='start', type=float, default=-math.inf, help='first scan stamp shown [s]')
    parser.add_argument('--to', dest='end', type=float, default=math.inf, help='last scan stamp shown [s]')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        help='an obstacle_monitor parameter other than the shipped one (repeatable)')
    args = parser.parse_args(argv)
    scans = differ = 0
    for row in replay(args.recording, settings(args.set)):
        scans += 1
        differ += row.recorded is not None and row.recorded != row.decision
        if not args.start <= row.t <= args.end:
            continue
        gap = '' if row.true_gap_m is None else f' true gap {row.true_gap_m:5.2f} m at {row.true_bearing_deg:4.0f} deg'
        recorded = '?' if row.recorded is None else (row.recorded or '-')
        bodies = ' '.join(f'#{i} at {c} v {v} ({n} returns, {age:g} s ago)' for i, c, v, n, age in row.bodies)
        print(f't={row.t:7.2f}{gap} | recorded {recorded:8s} replayed {row.decision or "-":8s} | {bodies}')
        if row.reason:
            print(f'          {row.reason}')
        if row.alert:
            print(f'          would alert: {row.alert}')
    print(f'replay_monitor: {scans} scans replayed, {differ} decided otherwise than recorded', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
