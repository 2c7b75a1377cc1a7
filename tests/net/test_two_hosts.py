"""The graph split over two hosts: two network namespaces joined by a veth pair, DDS over UDP across it.

The robot half (`bringup.py --role robot`: the simulator and the safety stop) runs in namespace a, the
workstation half (`--role workstation`: FastSLAM, the monitor, the planner, the controller and the mission)
in namespace b. Fast DDS is forced onto UDPv4 (FASTDDS_BUILTIN_TRANSPORTS), and the veth's byte counters show
that the traffic crossed. Where namespaces cannot be made the tests are skipped with the reason.

The degraded-link tests take 40-110 s each and are marked `missions` (`make test-missions`; the network
bench, `scripts/bench.py --only network`, runs the same missions at every rate and loss); the others run in
`make test` (about 80 s together).
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import two_hosts
from two_hosts import TwoHosts

REPO = Path(__file__).resolve().parents[2]
BRINGUP = REPO / 'scripts' / 'bringup.py'
REASON = two_hosts.unavailable_reason()
pytestmark = [pytest.mark.slow, pytest.mark.skipif(REASON is not None, reason=f'two hosts: {REASON}')]
CLEARANCE_BAR_M = 0.28
MISSION_TIMEOUT_S = 240


class Half:
    """One bringup half in its namespace, its output in a file."""

    def __init__(self, hosts, side, role, run_dir, *flags):
        self.log_path = run_dir / f'{role}.log'
        self.run_dir = run_dir / role
        environment = {**os.environ, 'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
        environment.pop('ROS_AUTOMATIC_DISCOVERY_RANGE', None)  # bringup sets it for its role
        with open(self.log_path, 'w') as log:
            self.process = hosts.popen(side, [sys.executable, str(BRINGUP), '--role', role, '--domain-id', '23',
                                              '--run-dir', str(self.run_dir), '--real-time-factor', '0',
                                              '--timeout', str(MISSION_TIMEOUT_S), '--quiet', *flags],
                                       stdout=log, stderr=subprocess.STDOUT, env=environment,
                                       start_new_session=True)

    def log(self):
        return self.log_path.read_text(errors='replace')

    def wait(self, timeout):
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.stop()
            raise AssertionError(f'{self.log_path.name} did not end within {timeout} s:\n{self.log()[-4000:]}')

    def stop(self):
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGINT)
            try:
                return self.process.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                return self.process.wait()
        return self.process.returncode

    def wait_for_log(self, text, timeout):
        deadline = time.monotonic() + timeout
        while text not in self.log():
            assert self.process.poll() is None, f'{self.log_path.name} ended:\n{self.log()[-4000:]}'
            assert time.monotonic() < deadline, f'no {text!r} in {self.log_path.name}:\n{self.log()[-4000:]}'
            time.sleep(0.2)  # polling a log file written by another process


@pytest.fixture
def hosts():
    with TwoHosts() as made:
        yield made


def run_split_mission(hosts, run_dir, robot_flags=(), workstation_flags=()):
    """Both halves, the workstation's mission to the goal; (exit code, summary, bytes over the link, halves)."""
    before = hosts.link_bytes()
    robot = Half(hosts, 'a', 'robot', run_dir, *robot_flags)
    workstation = Half(hosts, 'b', 'workstation', run_dir, '--until-goal', *workstation_flags)
    try:
        code = workstation.wait(MISSION_TIMEOUT_S + 60)
    finally:
        robot_code = robot.stop()
    after = hosts.link_bytes()
    crossed = {side: (after[side][0] - before[side][0], after[side][1] - before[side][1]) for side in after}
    summary_path = workstation.run_dir / 'summary.json'
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    assert robot_code == 0, robot.log()[-4000:]
    return code, summary, crossed, (robot, workstation)


def assert_safe_arrival(code, summary, log):
    assert code == 0, log[-4000:]
    assert summary['reached_goal'] and summary['verdict_source'] == 'ground_truth'
    assert summary['collisions'] == 0
    assert summary['min_clearance_m'] >= CLEARANCE_BAR_M


def test_two_hosts_subnet_discovery_carries_the_mission_over_udp(hosts, tmp_path):
    code, summary, crossed, (robot, workstation) = run_split_mission(hosts, tmp_path)
    assert_safe_arrival(code, summary, workstation.log())
    # The scans alone are 667 x 4 bytes at 10 Hz: a mission of ~40 s of sim time sends megabytes a -> b.
    assert crossed['a'][1] > 2_000_000 and crossed['b'][0] > 2_000_000, crossed
    assert crossed['b'][1] > 100_000, crossed  # commands and the plan, b -> a
    assert 'ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET' in workstation.log()
    assert '(the robot half included)' in workstation.log() and '(the workstation half included)' in robot.log()


def test_two_hosts_static_peers_without_multicast(hosts, tmp_path):
    code, summary, crossed, (_robot, workstation) = run_split_mission(
        hosts, tmp_path, ('--static-peers', hosts.addresses['b'], '--discovery-range', 'LOCALHOST'),
        ('--static-peers', hosts.addresses['a'], '--discovery-range', 'LOCALHOST'))
    assert_safe_arrival(code, summary, workstation.log())
    assert crossed['a'][1] > 2_000_000, crossed
    assert f"ROS_STATIC_PEERS='{hosts.addresses['a']}'" in workstation.log()


def test_two_hosts_each_half_waits_for_the_other_and_a_lost_half_stops_the_robot(hosts, tmp_path):
    """The workstation starts alone and names what it waits for; once the mission runs, the link is cut:
    the robot half says it lost the workstation and stops the robot, the workstation says it lost the robot."""
    workstation = Half(hosts, 'b', 'workstation', tmp_path, '--until-goal')
    robot = None
    try:
        workstation.wait_for_log('waiting for the robot half on the other host: nao_sim, safety_stop', 60)
        robot = Half(hosts, 'a', 'robot', tmp_path)
        robot.wait_for_log('graph up', 60)
        workstation.wait_for_log('phase=walking', 120)
        # Discovered is not yet matched: wait until the controller's commands reach the safety stop.
        safety_log = robot.run_dir / 'safety_stop.log'
        deadline = time.monotonic() + 60
        while 'safety stop released' not in (safety_log.read_text(errors='replace') if safety_log.exists() else ''):
            assert time.monotonic() < deadline, f'no command reached the safety stop:\n{robot.log()}'
            time.sleep(0.2)  # polling a log file written by another process
        hosts.set_link(False)
        robot.wait_for_log('lost the other half (fastslam, obstacle_monitor, foql_planner, fpi_controller)', 30)
        workstation.wait_for_log('lost the other half (nao_sim, safety_stop)', 30)
        # The watchdogs next to the robot, as documented: the safety stop without commands, the simulator's
        # command watchdog. (The workstation's clock is the simulator's /clock: it stops with the link, so
        # there its pose watchdog cannot fire; with a real robot's wall clock it would.)
        for log, text in ((robot.run_dir / 'safety_stop.log', 'no command on /cmd_vel_nav for more than'),
                          (robot.run_dir / 'nao_sim.log', 'robot stopped by the watchdog')):
            deadline = time.monotonic() + 30
            while text not in (log.read_text(errors='replace') if log.exists() else ''):
                assert time.monotonic() < deadline, f'no {text!r} in {log}'
                time.sleep(0.2)  # polling a log file written by another process
    finally:
        hosts.set_link(True)
        workstation.stop()
        if robot is not None:
            assert robot.stop() == 0, robot.log()[-4000:]


@pytest.mark.missions  # 40-110 s each at a real-time factor of 1: `make test-missions`, and the network bench
@pytest.mark.parametrize('rate, loss_percent', [('5mbit', 0), ('5mbit', 3)])
def test_two_hosts_over_a_degraded_link_still_reach_the_goal(hosts, tmp_path, rate, loss_percent):
    """A bandwidth cap (tbf) and random loss (nftables) on both ends; delay and jitter cannot be emulated here
    (no netem). The mission reaches the goal with 0 collisions, at the real-time factor of a real robot."""
    if loss_percent:
        reason = two_hosts.drop_unavailable_reason()
        if reason:
            pytest.skip(reason)
        hosts.drop_randomly(loss_percent)
    hosts.limit_rate(rate)
    code, summary, crossed, (_robot, workstation) = run_split_mission(
        hosts, tmp_path, ('--real-time-factor', '1'), ('--real-time-factor', '1'))
    assert_safe_arrival(code, summary, workstation.log())
