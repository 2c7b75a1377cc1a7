"""The fault-injection suite's mission harness: bringup runs the whole graph, the test's probe breaks it."""
import json
import os
import signal
import sys
from pathlib import Path

from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry, Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

REPO = Path(__file__).resolve().parents[2]
BRINGUP = REPO / 'scripts' / 'bringup.py'
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
NODE_MODULES = ('nao_foql_sim.sim_node', 'nao_fastslam.fastslam_node', 'nao_foql_planner.obstacle_monitor_node',
                'nao_foql_planner.foql_planner_node', 'nao_fpi_controller.fpi_controller_node',
                'nao_safety.safety_stop_node')


def node_processes(run_dir):
    """pid -> command line of the node processes bringup started for this run (found by their ROS_LOG_DIR)."""
    marker = f'ROS_LOG_DIR={run_dir / "ros_log"}'.encode()
    found = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if marker in (entry / 'environ').read_bytes().split(b'\0'):
                command = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode()
                if any(module in command for module in NODE_MODULES):
                    found[int(entry.name)] = command
        except OSError:
            continue
    return found


def pid_of(run_dir, module):
    pids = [pid for pid, command in node_processes(run_dir).items() if module in command]
    assert len(pids) == 1, f'{module}: {pids}'
    return pids[0]


class Mission:
    """One bringup run in the test's ROS domain, and what the probe sees of it."""

    def __init__(self, graph, run_dir, *flags, real_time_factor='0', timeout=240):
        self.graph, self.run_dir = graph, Path(run_dir)
        self.process = graph.start('bringup', [sys.executable, str(BRINGUP), '--domain-id', str(graph.domain_id),
                                               '--real-time-factor', real_time_factor, '--run-dir', str(run_dir),
                                               '--timeout', str(timeout), *flags])
        self.process.may_exit = True
        node = graph.node
        self.goal_publisher = node.create_publisher(PoseStamped, '/goal_pose', 10)
        self.paths = graph.subscribe('/foql/path', PathMsg, LATCHED)
        self.commands = graph.subscribe('/cmd_vel', Twist)
        self.clock = graph.subscribe('/clock', Clock, 10)
        self.odom = graph.subscribe('/odom', Odometry)

    def log(self):
        """bringup's output so far: its own lines and every node's, prefixed with the node's name."""
        return Path(self.process.log_path).read_text(errors='replace')

    def node_log(self, name):
        path = self.run_dir / f'{name}.log'
        return path.read_text(errors='replace') if path.exists() else ''

    def wait_for_log(self, text, timeout=120.0, what=None):
        self.graph.spin_until(lambda: text in self.log(), timeout, what or repr(text))

    def wait_for_avoidance(self, timeout=150.0):
        """Until an avoidance path is being followed; returns it."""
        self.graph.spin_until(lambda: any(len(p.poses) > 0 for p in self.paths), timeout, 'an avoidance path')
        return next(p for p in self.paths if len(p.poses) > 0)

    def wait_walking(self, timeout=120.0):
        self.graph.spin_until(lambda: any(c.linear.x > 0.01 for c in self.commands), timeout, 'the robot walking')

    def sim_time(self):
        stamp = self.clock[-1].clock if self.clock else None
        return stamp

    def send_goal(self, x, y, frame='map', stamp=None):
        goal = PoseStamped()
        goal.header.frame_id = frame
        if stamp is not None:
            goal.header.stamp = stamp
        goal.pose.position.x, goal.pose.position.y = x, y
        goal.pose.orientation.w = 1.0
        self.graph.spin_until(lambda: self.goal_publisher.get_subscription_count() > 0, 30.0, 'the planner on /goal_pose')
        self.goal_publisher.publish(goal)

    def kill(self, module, sig=signal.SIGKILL):
        os.kill(pid_of(self.run_dir, module), sig)

    def finish(self, timeout=300.0):
        """Wait for bringup to end; (exit code, summary)."""
        code = self.graph.wait_for_exit(self.process, timeout)
        summary_path = self.run_dir / 'summary.json'
        return code, (json.loads(summary_path.read_text()) if summary_path.exists() else {})


