#!/usr/bin/env python3
"""Start the nao-foql node graph and run the mission (there is no launch file here).

Each node is a separate OS process started with its params YAML; bringup gives
them an isolated environment (domain id, localhost discovery, log dir), waits
for the graph, publishes the goal, shows progress and prefixed node logs, and
stops everything on Ctrl-C/SIGTERM with no orphan processes. If a node dies it
stops the robot, names the node with its last log lines and exits non-zero.

    python scripts/bringup.py --scenario paper_two_obstacles --until-goal

It ends with one line `bringup: <how it ended>` and this exit code:
    0  goal reached (in simulation: the true pose within 0.15 m of the goal), or stopped by Ctrl-C/SIGTERM
    1  a node died, failed to start or to stop cleanly (non-zero exit while stopping)
    2  --timeout before the goal
    3  goal unreachable (the planner says why) or the goal was rejected
    4  belief and truth disagree (the controller believes it arrived and the robot is not there,
       or FastSLAM's estimate stayed far from the truth)
    5  goal reached, but with collisions
"""
import argparse
import collections
import json
import os
import signal
import subprocess
import sys
import threading
import time
from datetime import datetime
from pathlib import Path

from venv_bootstrap import REPO_ROOT, ensure_venv

ensure_venv()

import rclpy  # noqa: E402  (after the venv switch)
from geometry_msgs.msg import PoseStamped, Twist  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from sensor_msgs.msg import LaserScan  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402

from mission_monitor import EXIT_COLLISION, EXIT_FAILED, EXIT_REACHED, EXIT_TIMEOUT, MissionMonitor  # noqa: E402
from process_guard import die_with_parent  # noqa: E402
from nao_live_view.exposure import is_loopback, no_authentication_warning  # noqa: E402
from nao_foql_sim.scenario import ScenarioError, load_scenario  # noqa: E402

SRC = REPO_ROOT / 'ros2_ws' / 'src'
ALGORITHMS = ('traditional', 'optimized', 'foql', 'foql_plus', 'astar')
"""nao_foql_planner.planning.PLANNERS, spelled out so that bringup starts without numba (a test checks they agree)."""


class NodeSpec:
    """How to start one node of the graph. A viewer's death once it has said `ready_line` does not end the
    mission (it only watches); before that it could not start, and the run ends as for any node."""

    def __init__(self, name, package, module, viewer=False, ready_line=None):
        self.name = name
        self.package = package
        self.module = module
        self.viewer = viewer
        self.ready_line = ready_line

    @property
    def params_file(self):
        return SRC / self.package / 'config' / f'{self.name}.yaml'


NODE_SPECS = {spec.name: spec for spec in (
    NodeSpec('nao_sim', 'nao_foql_sim', 'nao_foql_sim.sim_node'),
    NodeSpec('nao_bridge', 'nao_foql_sim', 'nao_foql_sim.nao_bridge_node'),
    NodeSpec('fastslam', 'nao_fastslam', 'nao_fastslam.fastslam_node'),
    NodeSpec('obstacle_monitor', 'nao_foql_planner', 'nao_foql_planner.obstacle_monitor_node'),
    NodeSpec('foql_planner', 'nao_foql_planner', 'nao_foql_planner.foql_planner_node'),
    NodeSpec('fpi_controller', 'nao_fpi_controller', 'nao_fpi_controller.fpi_controller_node'),
    NodeSpec('safety_stop', 'nao_safety', 'nao_safety.safety_stop_node'),
    NodeSpec('live_view', 'nao_live_view', 'nao_live_view.live_view_node', viewer=True,
             ready_line='Foxglove WebSocket server on'),
)}
ROBOT_NODE = {'sim': 'nao_sim', 'nao': 'nao_bridge'}
GRAPH_NODES = ['fastslam', 'obstacle_monitor', 'foql_planner', 'fpi_controller', 'safety_stop']
ROLES = ('robot', 'workstation')
"""--role: the robot half runs the robot (simulator or bridge) and the safety stop, the last line of defence next
to the laser it reads; the workstation half runs the rest and the mission (goal, verdict, report)."""
WORKSTATION_NODES = ['fastslam', 'obstacle_monitor', 'foql_planner', 'fpi_controller']
LINK_TIMEOUT_S = 1.0    # no message from the other half for this long (wall): it is lost
LINK_START_GRACE_S = 4.0  # after the other half is discovered, the time it has to be heard before that applies
FRESH_CHECK_S = 0.5     # the goal is given once the monitor's checks are this fresh (sim or wall clock)
WAIT_REPORT_S = 5.0     # while waiting for the other half, say what is missing this often
END_WHEN_REACHED = (EXIT_REACHED, EXIT_COLLISION)  # these end a run only with --until-goal; other outcomes always


class NodeProcess:
    """A node in its own process group; its output is prefixed and the tail kept for errors."""

    def __init__(self, spec, argv, env, quiet, log_dir):
        self.spec = spec
        self.tail = collections.deque(maxlen=40)
        self.stopped_running = False  # it was running when bringup stopped it (not dead before)
        self.ready = False            # it has printed spec.ready_line
        self.stop_code = None         # its exit code once stopped
        self._log = open(log_dir / f'{spec.name}.log', 'w')
        self._quiet = quiet
        self.popen = subprocess.Popen(
            argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            preexec_fn=die_with_parent, text=True, bufsize=1)
        self._reader = threading.Thread(target=self._read_output, daemon=True)
        self._reader.start()

    def _read_output(self):
        for line in self.popen.stdout:
            line = line.rstrip('\n')
            self.tail.append(line)
            if self.spec.ready_line and self.spec.ready_line in line:
                self.ready = True
            self._log.write(line + '\n')
            self._log.flush()
            if not self._quiet:
                print(f'[{self.spec.name}] {line}', flush=True)

    def running(self):
        return self.popen.poll() is None

    def signal_group(self, sig):
        try:
            os.killpg(self.popen.pid, sig)
        except ProcessLookupError:
            pass

    def group_alive(self):
        try:
            os.killpg(self.popen.pid, 0)
            return True
        except ProcessLookupError:
            return False

    def wait_gone(self, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.popen.poll()
            if not self.group_alive():
                return True
            time.sleep(0.05)
        return False

    def stop(self, timeout=8.0):
        """SIGINT, then SIGKILL after timeout; returns the exit code once the whole process group is gone."""
        if self.stop_code is not None:
            return self.stop_code
        if self.running():
            self.stopped_running = True
        self.signal_group(signal.SIGINT)
        if not self.wait_gone(timeout):
            self.signal_group(signal.SIGKILL)
            self.wait_gone(5.0)
        self.popen.wait(timeout=5.0)
        self._reader.join(timeout=2.0)
        self._log.close()
        self.stop_code = self.popen.returncode
        return self.stop_code


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scenario', default='paper_two_obstacles', help='shipped scenario name or YAML path')
    parser.add_argument('--algorithm', choices=ALGORITHMS, help='learner of foql_planner, or its exact baseline astar (default: its params file)')
    parser.add_argument('--seed', type=int, help='seed of the simulator noise and of the learner')
    parser.add_argument('--gui', action='store_true', help='open the pybullet window')
    parser.add_argument('--robot', choices=sorted(ROBOT_NODE), default='sim', help='simulator or a real NAO')
    parser.add_argument('--nao-ip', help='NAO address (with --robot nao)')
    parser.add_argument('--nao-port', type=int, help='NAOqi port (with --robot nao, default 9559)')
    parser.add_argument('--until-goal', action='store_true', help='exit when the goal is reached')
    parser.add_argument('--timeout', type=float, help='give up after this many wall-clock seconds')
    parser.add_argument('--summary', type=Path, help='also write summary.json to this path')
    parser.add_argument('--record', type=Path, help='record all topics to this MCAP file (rosbag2 layout)')
    parser.add_argument('--run-dir', type=Path, help='where summary.json and report.png go (default runs/<time>)')
    parser.add_argument('--nodes', nargs='+', metavar='NODE',
                        help=f'start only these nodes (of {", ".join(NODE_SPECS)}); the rest run elsewhere')
    parser.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 42)')
    parser.add_argument('--role', choices=ROLES,
                        help='start one half of a graph split over two hosts (docs/deployment.md): robot = the robot '
                             'node and safety_stop, workstation = the rest and the mission; implies '
                             '--discovery-range SUBNET unless --static-peers')
    parser.add_argument('--static-peers', metavar='ADDR[;ADDR]',
                        help='ROS_STATIC_PEERS: the other host(s), discovered by unicast (no multicast needed)')
    parser.add_argument('--discovery-range', choices=['LOCALHOST', 'SUBNET'],
                        help='ROS_AUTOMATIC_DISCOVERY_RANGE (default LOCALHOST; SUBNET with --role and no '
                             '--static-peers); SUBNET to spread nodes over machines')
    parser.add_argument('--param', action='append', default=[], metavar='NODE:NAME:=VALUE',
                        help='override one ROS parameter of one node (repeatable)')
    parser.add_argument('--real-time-factor', type=float, help='simulator speed (0 = as fast as possible)')
    parser.add_argument('--quiet', action='store_true', help='do not echo node logs (they are in the run dir)')
    parser.add_argument('--foxglove', action='store_true',
                        help='also start live_view: every topic over the Foxglove WebSocket protocol (README '
                             '"Watch it live")')
    parser.add_argument('--foxglove-port', type=int, default=8765, help='its port (default 8765)')
    parser.add_argument('--foxglove-host', default='127.0.0.1',
                        help='the address it binds to (default 127.0.0.1; the protocol has no authentication)')
    args = parser.parse_args(argv)
    if not 0 <= args.foxglove_port <= 65535:
        parser.error(f'--foxglove-port {args.foxglove_port}: expected 0-65535')
    if (args.foxglove_port != 8765 or args.foxglove_host != '127.0.0.1') and not args.foxglove:
        parser.error('--foxglove-port and --foxglove-host go with --foxglove')
    if args.robot == 'nao' and not args.nao_ip:
        parser.error('--robot nao needs --nao-ip')
    if args.role and args.nodes:
        parser.error('--role and --nodes: give one of them (--role chooses the nodes)')
    if args.role == 'robot' and (args.until_goal or args.record or args.summary):
        parser.error('--until-goal, --record and --summary belong to the workstation half (the mission runs there)')
    if args.discovery_range is None:
        args.discovery_range = 'SUBNET' if args.role and not args.static_peers else 'LOCALHOST'
    for name in args.nodes or []:
        if name not in NODE_SPECS:
            parser.error(f'--nodes: unknown node {name!r}; expected some of {", ".join(NODE_SPECS)}')
    for override in args.param:
        node, _, assignment = override.partition(':')
        if node not in NODE_SPECS or ':=' not in assignment:
            parser.error(f'--param {override!r}: expected NODE:NAME:=VALUE with NODE one of {", ".join(NODE_SPECS)}')
    return args


def node_overrides(args, scenario):
    """ROS parameter overrides per node from the command-line flags."""
    sim_time = args.robot == 'sim'
    overrides = {name: [f'use_sim_time:={str(sim_time).lower()}'] for name in NODE_SPECS}
    overrides['nao_sim'] += [f'scenario:={scenario.source}', f'gui:={str(args.gui).lower()}']
    if sim_time:
        # Sim stamps are exact and the simulator waits for every command (lockstep): each control tick can
        # wait for the pose of the very scan taken at it, so FastSLAM and the monitor never fall a scan
        # behind, at any real-time factor. A real robot's stamps carry latency: its params file keeps 0.15 s.
        overrides['fpi_controller'].append('fresh_pose_age_s:=0.05')
    if args.seed is not None:
        overrides['nao_sim'].append(f'seed:={args.seed}')
        overrides['foql_planner'].append(f'seed:={args.seed}')
        overrides['fastslam'].append(f'seed:={args.seed}')
    if args.real_time_factor is not None:
        overrides['nao_sim'].append(f'real_time_factor:={args.real_time_factor}')
    if args.algorithm:
        overrides['foql_planner'].append(f'algorithm:={args.algorithm}')
    overrides['live_view'] += [f'port:={args.foxglove_port}', f'host:={args.foxglove_host}']
    if args.nao_ip:
        overrides['nao_bridge'].append(f'nao_ip:={args.nao_ip}')
    if args.nao_port:
        overrides['nao_bridge'].append(f'nao_port:={args.nao_port}')
    for override in args.param:
        node, _, assignment = override.partition(':')
        overrides[node].append(assignment)
    return overrides


def node_argv(spec, overrides):
    argv = [sys.executable, '-u', '-m', spec.module, '--ros-args', '-r', f'__node:={spec.name}']
    if spec.params_file.is_file():
        argv += ['--params-file', str(spec.params_file)]
    for assignment in overrides:
        argv += ['-p', assignment]
    return argv


class Bringup:
    def __init__(self, args):
        self.args = args
        try:
            self.scenario = load_scenario(args.scenario)
        except ScenarioError as error:
            sys.exit(f'bringup: {error}')
        self.run_dir = args.run_dir or REPO_ROOT / 'runs' / datetime.now().strftime('%Y%m%d-%H%M%S')
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.domain_id = args.domain_id if args.domain_id is not None else int(os.environ.get('ROS_DOMAIN_ID', 42))
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id),
                        ROS_AUTOMATIC_DISCOVERY_RANGE=args.discovery_range,
                        ROS_LOG_DIR=str(self.run_dir / 'ros_log'), PYTHONUNBUFFERED='1')
        if args.static_peers:
            self.env['ROS_STATIC_PEERS'] = args.static_peers
        self.env.update(discovery_profile(os.environ))
        self.env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
        os.environ.update({key: self.env[key] for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                                          'ROS_LOG_DIR', 'ROS_STATIC_PEERS', PROFILES_VARIABLE)
                           if key in self.env})
        robot_half = [ROBOT_NODE[args.robot], 'safety_stop']
        halves = {'robot': (robot_half, WORKSTATION_NODES), 'workstation': (WORKSTATION_NODES, robot_half)}
        selected, self.peers = halves[args.role] if args.role else (args.nodes or robot_half[:1] + GRAPH_NODES, [])
        if args.foxglove and 'live_view' not in selected:
            selected = list(selected) + ['live_view']
        self.specs = [NODE_SPECS[name] for name in selected]
        self.processes = []
        self.lost_viewers = []
        self.stop_requested = None
        self.started_wall = time.monotonic()

    @property
    def other_role(self):
        return ROLES[1 - ROLES.index(self.args.role)]

    def _request_stop(self, signum, _frame):
        self.stop_requested = signal.Signals(signum).name

    def start_nodes(self):
        overrides = node_overrides(self.args, self.scenario)
        for spec in self.specs:
            self.processes.append(NodeProcess(spec, node_argv(spec, overrides[spec.name]), self.env,
                                              self.args.quiet, self.run_dir))
        print(f'bringup: started {", ".join(spec.name for spec in self.specs)} ({self.discovery_text()}); '
              f'to watch from another terminal: export {self.discovery_text(" ")}', flush=True)
        if self.args.foxglove:
            print(f'bringup: live view on ws://{self.args.foxglove_host}:{self.args.foxglove_port} (Foxglove: Open '
                  f'connection > Foxglove WebSocket; layout docs/foxglove/nao_foql_layout.json)', flush=True)
            if not is_loopback(self.args.foxglove_host):
                print(f'bringup: warning: {no_authentication_warning(self.args.foxglove_host, self.args.foxglove_port)}',
                      file=sys.stderr, flush=True)

    def discovery_text(self, separator=', '):
        keys = ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS')
        return separator.join(f"{key}={self.env[key]!r}" if key == 'ROS_STATIC_PEERS' else f'{key}={self.env[key]}'
                              for key in keys if key in self.env)

    def dead_node(self):
        """The first node that died; a viewer that dies once it was ready is named once and the mission goes on
        (it only watches: the robot does not need it)."""
        for process in self.processes:
            if process.running() or process in self.lost_viewers:
                continue
            process.popen.wait()
            process._reader.join(timeout=2.0)   # its last lines, the ready line among them
            if process.spec.viewer and process.ready:
                self.lost_viewers.append(process)
                last = '\n'.join(f'    {line}' for line in list(process.tail)[-10:])
                print(f'bringup: {process.spec.name} died with exit code {process.popen.poll()}; it only watches, '
                      f'the mission goes on. Its last log lines:\n{last}', file=sys.stderr, flush=True)
                continue
            return process
        return None

    def stop_robot(self, stop_publisher):
        """Stop the controller first, then command zero velocity so the robot stands still."""
        controller = next((p for p in self.processes if p.spec.name == 'fpi_controller' and p.running()), None)
        if controller:
            controller.stop()
        for _ in range(3):
            stop_publisher.publish(Twist())

    def run(self):
        signal.signal(signal.SIGINT, self._request_stop)
        signal.signal(signal.SIGTERM, self._request_stop)
        # bringup handles SIGINT/SIGTERM itself (stop the robot, then the nodes, then write the report).
        rclpy.init(domain_id=self.domain_id, signal_handler_options=SignalHandlerOptions.NO)
        # Each half's own name, so that a graph split over two hosts shows which bringup is which.
        node = rclpy.create_node(f'bringup_{self.args.role}' if self.args.role else 'bringup', parameter_overrides=[
            rclpy.parameter.Parameter('use_sim_time', value=self.args.robot == 'sim')])
        # The robot half judges nothing: the mission, and the traffic its monitor reads, stay on the workstation.
        monitor = None if self.args.role == 'robot' else MissionMonitor(node, self.scenario)
        stop_publisher = node.create_publisher(Twist, '/cmd_vel', 10)
        recorder = None
        if self.args.record:
            from mcap_recorder import McapRecorder
            recorder = McapRecorder(node, self.args.record)
        exit_code, reason = EXIT_REACHED, 'finished'
        link = LinkWatch(node, self.args.role, self.peers)
        try:
            self.start_nodes()
            self.wait_for_graph(node)
            link.arm()
            if self.args.role == 'robot':
                exit_code, reason = self.serve_robot_half(node, link, stop_publisher)
            else:
                self.wait_until_walkable(node)
                monitor.publish_goal(self._goal_publisher(node))
                exit_code, reason = self.supervise(node, monitor, link)
        except SystemExit as error:
            exit_code, reason = EXIT_FAILED, str(error)
        finally:
            unclean = ''
            try:
                if exit_code != 0 or self.stop_requested:
                    self.stop_robot(stop_publisher)
            finally:
                unclean = self.stop_all()
            if unclean:
                print(f'bringup: {unclean}', file=sys.stderr, flush=True)
                if exit_code == EXIT_REACHED:
                    exit_code, reason = EXIT_FAILED, f"{reason}; but {unclean}"
            if recorder:
                recorder.close()
                print(f'bringup: recorded {sum(recorder.message_counts.values())} messages on '
                      f'{len(recorder.message_counts)} topics to {self.args.record}')
            if monitor is not None:
                summary = monitor.summary(wall_time_s=time.monotonic() - self.started_wall)
                summary.update(exit_code=exit_code, outcome=reason)
                self.write_outputs(monitor, summary)
            node.destroy_node()
            rclpy.try_shutdown()
        print(f'bringup: {reason}', flush=True)
        return exit_code

    def _goal_publisher(self, node):
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        return node.create_publisher(PoseStamped, '/goal_pose', latched)

    def wait_for_graph(self, node, timeout=60.0):
        """Wait until every started node, and with --role the other half's, is visible in the graph
        (discovery, not a fixed sleep). The other half may start later: it is waited for without a limit,
        and named every WAIT_REPORT_S."""
        own, peers = {spec.name for spec in self.specs}, set(self.peers)
        deadline, report = time.monotonic() + timeout, time.monotonic() + WAIT_REPORT_S
        while True:
            names = set(node.get_node_names())
            if own | peers <= names:
                break
            self.check_alive()
            if self.stop_requested:
                raise SystemExit(f'stopped by {self.stop_requested} while starting')
            if not own <= names and time.monotonic() > deadline:
                raise SystemExit(f'nodes not discovered after {timeout:.0f} s: {", ".join(sorted(own - names))}')
            if own <= names and time.monotonic() > report:
                report = time.monotonic() + WAIT_REPORT_S
                other = self.other_role
                print(f'bringup: waiting for the {other} half on the other host: {", ".join(sorted(peers - names))} '
                      f'not discovered yet (start it there with --role {other} and {self.discovery_text()}; '
                      f'docs/deployment.md says what to check)', flush=True)
            rclpy.spin_once(node, timeout_sec=0.1)
        print(f'bringup: graph up after {time.monotonic() - self.started_wall:.1f} s'
              + (f' (the {self.other_role} half included)' if self.args.role else ''),
              flush=True)

    def wait_until_walkable(self, node, timeout=60.0):
        """Wait until the obstacle monitor checks scans as they come (a /foql/monitor/checked stamp at most
        FRESH_CHECK_S old): the robot walks only on checked poses, so a goal given earlier is a goal the
        robot stands before while FastSLAM and the monitor warm up; in simulation at real-time factor 0
        the clock runs meanwhile, and up to 12 s of that standing was counted in the time to the goal."""
        if 'obstacle_monitor' not in {spec.name for spec in self.specs} | set(self.peers):
            return
        checked = []
        subscription = node.create_subscription(Header, '/foql/monitor/checked', checked.append, 10)
        began = time.monotonic()
        report = began + WAIT_REPORT_S
        try:
            while time.monotonic() - began < timeout:
                now = node.get_clock().now().nanoseconds * 1e-9
                if checked and now - (checked[-1].stamp.sec + checked[-1].stamp.nanosec * 1e-9) <= FRESH_CHECK_S:
                    return
                self.check_alive()
                if self.stop_requested:
                    raise SystemExit(f'stopped by {self.stop_requested} while starting')
                if time.monotonic() > report:
                    report = time.monotonic() + WAIT_REPORT_S
                    print('bringup: waiting for the obstacle monitor to check scans as they come '
                          f'({len(checked)} checked so far) before giving the goal', flush=True)
                rclpy.spin_once(node, timeout_sec=0.05)
            print(f'bringup: the obstacle monitor checked no fresh scan in {timeout:.0f} s: giving the goal anyway '
                  '(the robot walks only on checked poses)', flush=True)
        finally:
            node.destroy_subscription(subscription)

    def check_alive(self):
        dead = self.dead_node()
        if dead:
            dead.popen.wait()
            last = '\n'.join(f'    {line}' for line in list(dead.tail)[-15:])
            raise SystemExit(f'node {dead.spec.name} died with exit code {dead.popen.returncode}; '
                             f'robot stopped. Its last log lines:\n{last}')

    def serve_robot_half(self, node, link, stop_publisher):
        """The robot half: keep the robot's nodes up until Ctrl-C/SIGTERM; when the workstation half goes
        silent, command zero (the simulator's and the bridge's own watchdogs stop the robot too)."""
        while True:
            rclpy.spin_once(node, timeout_sec=0.05)
            self.check_alive()
            if self.stop_requested:
                return EXIT_REACHED, f'stopped by {self.stop_requested}'
            if link.newly_lost():
                self.stop_robot(stop_publisher)

    def supervise(self, node, monitor, link):
        last_progress = 0.0
        while True:
            rclpy.spin_once(node, timeout_sec=0.05)
            self.check_alive()
            link.newly_lost()
            if self.stop_requested:
                return EXIT_REACHED, f'stopped by {self.stop_requested}'
            elapsed = time.monotonic() - self.started_wall
            decided = monitor.outcome()
            if decided is not None and (self.args.until_goal or decided[0] not in END_WHEN_REACHED):
                return decided
            if self.args.timeout is not None and elapsed > self.args.timeout:
                return EXIT_TIMEOUT, (f'timeout after {self.args.timeout:.0f} s before the goal: '
                                      f'{monitor.progress_line()}')
            if elapsed - last_progress >= 2.0:
                last_progress = elapsed
                print(f'bringup: {monitor.progress_line()}', flush=True)

    def stop_all(self):
        """Stop every node; say which did not exit 0 while stopping (or could not be stopped), else ''."""
        for process in reversed(self.processes):
            process.stop()
        # One that died before it was stopped is named by check_alive already.
        unclean = [f'{p.spec.name} exited with code {p.stop_code} while stopping' for p in self.processes
                   if p.stopped_running and p.stop_code != 0]
        unclean += [f'could not stop {p.spec.name}' for p in self.processes if p.group_alive()]
        return '; '.join(unclean)

    def write_outputs(self, monitor, summary):
        with open(self.run_dir / 'summary.json', 'w') as output:
            json.dump(summary, output, indent=2)
        if self.args.summary:
            self.args.summary.parent.mkdir(parents=True, exist_ok=True)
            self.args.summary.write_text(json.dumps(summary, indent=2))
        try:
            monitor.render_report(self.run_dir / 'report.png')
        except ValueError as error:
            print(f'bringup: no report.png: {error}', file=sys.stderr)
        print(f'bringup: run directory {self.run_dir}', flush=True)


class LinkWatch:
    """With --role: whether the other half still talks, from a topic it always publishes (the controller's
    /cmd_vel_nav at its control rate; the robot's /scan at 10 Hz). One line when it goes silent for
    LINK_TIMEOUT_S and one when it is back."""

    TOPICS = {'robot': ('/cmd_vel_nav', Twist), 'workstation': ('/scan', LaserScan)}

    def __init__(self, node, role, peers):
        self.role, self.peers, self.last = role, peers, None
        self.lost = self.heard = False
        if role:
            topic, kind = self.TOPICS[role]
            self.topic = topic
            node.create_subscription(kind, topic, self._heard, qos_profile_sensor_data)

    def _heard(self, _msg):
        self.last, self.heard = time.monotonic(), True

    def arm(self):
        """The other half is discovered: from now it must be heard (its topics may match a little later, so the
        first silence counts from LINK_START_GRACE_S on). A half never heard is lost like one that went quiet."""
        if self.role and self.last is None:
            self.last = time.monotonic() + LINK_START_GRACE_S

    def newly_lost(self):
        """True once when the other half falls silent; says so, and once more when it is back."""
        if self.last is None:
            return False
        silent = time.monotonic() - self.last
        if silent <= LINK_TIMEOUT_S:
            if self.lost:
                print(f'bringup: the other half is back ({self.topic} again)', flush=True)
            self.lost = False
            return False
        if self.lost:
            return False
        self.lost = True
        stops = ('zero velocity commanded; the robot node\'s own command watchdog stops it as well'
                 if self.role == 'robot' else 'the robot half stops the robot (with a real robot the '
                 'controller holds still on its stale pose as well)')
        silence = (f'no {self.topic} for {silent:.1f} s (> {LINK_TIMEOUT_S:g} s)' if self.heard else
                   f'no {self.topic} at all since it was discovered')
        print(f'bringup: lost the other half ({", ".join(self.peers)}): {silence}; {stops}', flush=True)
        return True


PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
DISCOVERY_PROFILE = Path(__file__).resolve().parent / 'fastdds_discovery.xml'


def discovery_profile(environ):
    """The Fast DDS profile for the graph's nodes (fastdds_discovery.xml: more discovery announcements), unless
    the user gives one of their own (either variable Fast DDS 2.14 reads)."""
    if environ.get(PROFILES_VARIABLE) or environ.get('FASTDDS_DEFAULT_PROFILES_FILE'):
        return {}
    return {PROFILES_VARIABLE: str(DISCOVERY_PROFILE)}


def main(argv=None):
    return Bringup(parse_args(argv)).run()


if __name__ == '__main__':
    sys.exit(main())
