#!/usr/bin/env python3
"""Section `network` of scripts/bench.py: what the graph split over two hosts sends over the link, and how
little link it needs.

Two network namespaces joined by a veth pair (two_hosts.py), the robot half (`bringup.py --role robot`: the
simulator and the safety stop) in one, the workstation half in the other, Fast DDS on UDPv4, missions at a
real-time factor of 1 (the rates of a real robot). Figures:

- `<topic>.bytes_per_s` / `.messages_per_s`: serialized payload and messages per second, while the topic
  flows, of every topic that crosses the link (published on one side, read on the other), measured by a
  probe on the workstation side over an uncapped veth; `scan_latency_ms_p50/p99`: from the simulator's
  publication of a scan to the probe's reception across the link (DDS timestamps, one clock);
- `rate_<R>mbit_link_robot_to_workstation_bytes_per_s` / `..._workstation_to_robot_...`: everything the
  veth carried over the mission's wall time, start-up included (RTPS headers, discovery, acknowledgements),
  without the probe, and `rate_<R>mbit_time_to_goal_s`;
- `rate_<R>mbit_reached`: 1 if the mission reached its goal with 0 collisions over a link capped at R
  Mbit/s (tbf on both ends), for R = 5, 2, 1, 0.5, 0.25; `min_rate_mbit_reached`: the smallest of those;
- `loss_<P>pct_reached` (with the `nft` command): the same at 5 Mbit/s with P % of the packets dropped at
  random in each direction; `loss_<P>pct_min_clearance_m`.

This kernel has no netem: no delay or jitter can be added. Needs root and `ip`; without them the section is
empty and says why on stderr.

    python scripts/network_bench.py [--json PATH]
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from venv_bootstrap import ensure_venv

ensure_venv()

import two_hosts  # noqa: E402
from mission_bench import percentile  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
BRINGUP = REPO / 'scripts' / 'bringup.py'
DOMAIN_ID = 29
RATES_MBIT = (5.0, 2.0, 1.0, 0.5, 0.25)
LOSS_PERCENT = (2, 5)
MISSION_TIMEOUT_S = 240
ROBOT_SIDE = {'nao_sim', 'safety_stop', 'bringup_robot'}  # the node names of the robot half


def environment():
    env = {**os.environ, 'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4', 'ROS_DOMAIN_ID': str(DOMAIN_ID),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    env.pop('ROS_STATIC_PEERS', None)
    return env


def split_mission(hosts, run_dir: Path, probe_path: Path | None = None) -> dict:
    """One mission across the link; its summary, exit code, wall time and the veth's bytes per direction."""
    env = environment()
    common = ['--domain-id', str(DOMAIN_ID), '--real-time-factor', '1', '--quiet']
    before, began = hosts.link_bytes(), time.monotonic()
    with open(run_dir / 'robot.log', 'w') as robot_log, open(run_dir / 'workstation.log', 'w') as workstation_log:
        robot = hosts.popen('a', [sys.executable, str(BRINGUP), '--role', 'robot', '--run-dir', str(run_dir / 'robot'),
                                  *common], stdout=robot_log, stderr=subprocess.STDOUT, env=env,
                            start_new_session=True)
        probe = None
        if probe_path is not None:
            probe = hosts.popen('b', [sys.executable, __file__, '--probe', str(probe_path)], env=env,
                                start_new_session=True)
        workstation = hosts.popen('b', [sys.executable, str(BRINGUP), '--role', 'workstation', '--until-goal',
                                        '--timeout', str(MISSION_TIMEOUT_S), '--run-dir',
                                        str(run_dir / 'workstation'), *common],
                                  stdout=workstation_log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        try:
            code = workstation.wait(MISSION_TIMEOUT_S + 60)
        except subprocess.TimeoutExpired:
            os.killpg(workstation.pid, signal.SIGKILL)
            code = workstation.wait()
        wall = time.monotonic() - began
        for process in (probe, robot):
            if process is not None:
                os.killpg(process.pid, signal.SIGINT)
                try:
                    process.wait(30)
                except subprocess.TimeoutExpired:
                    os.killpg(process.pid, signal.SIGKILL)
    after = hosts.link_bytes()
    summary_path = run_dir / 'workstation' / 'summary.json'
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    return {'exit_code': code, 'summary': summary, 'wall_s': wall,
            'robot_to_workstation_bytes': after['a'][1] - before['a'][1],
            'workstation_to_robot_bytes': after['b'][1] - before['b'][1]}


def reached(run) -> bool:
    summary = run['summary']
    return run['exit_code'] == 0 and bool(summary.get('reached_goal')) and summary.get('collisions') == 0


def probe(out_path: Path, discover_period_s: float = 0.5):
    """Inside the workstation's namespace until SIGINT: bytes per topic crossing the link, scan latency."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from mcap_recorder import subscription_qos
    from rosgraph_types import message_class

    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('network_probe')
    counts, latencies, subscribed = {}, [], {}  # topic -> (bytes, messages, first and last time)

    def crossing(topic):
        """Published by one half and read by the other (names of the nodes, from the graph)."""
        publishers = {info.node_name for info in node.get_publishers_info_by_topic(topic)}
        readers = {info.node_name for info in node.get_subscriptions_info_by_topic(topic)} - {'network_probe'}
        return bool(publishers & ROBOT_SIDE and readers - ROBOT_SIDE or publishers - ROBOT_SIDE and readers & ROBOT_SIDE)

    def counter(topic):
        def heard(data, info):
            now = time.monotonic()
            total, messages, first, _last = counts.get(topic, (0, 0, now, now))
            counts[topic] = (total + len(data), messages + 1, first, now)
            if topic == '/scan':
                latencies.append((info['received_timestamp'] - info['source_timestamp']) * 1e-6)
        return heard

    last_discovery = 0.0
    while not stop:
        if time.monotonic() - last_discovery > discover_period_s:
            last_discovery = time.monotonic()
            for topic, types in node.get_topic_names_and_types():
                if topic not in subscribed and crossing(topic):
                    infos = node.get_publishers_info_by_topic(topic)
                    subscribed[topic] = node.create_subscription(message_class(types[0]), topic, counter(topic),
                                                                 subscription_qos(infos), raw=True)
        rclpy.spin_once(node, timeout_sec=0.05)
    out_path.write_text(json.dumps({'topics': {topic: {'bytes_per_s': total / max(last - first, 1e-9),
                                                        'messages_per_s': (messages - 1) / max(last - first, 1e-9),
                                                        'bytes_per_message': total / messages}
                                               for topic, (total, messages, first, last) in counts.items()},
                                    'scan_latency_ms': latencies}))
    node.destroy_node()
    rclpy.try_shutdown()


def bench_network() -> dict:
    reason = two_hosts.unavailable_reason()
    if reason:
        print(f'network bench: skipped: {reason}', file=sys.stderr)
        return {}
    figures = {}
    with tempfile.TemporaryDirectory(prefix='nao_foql_network_') as work:
        work = Path(work)
        with two_hosts.TwoHosts() as hosts:
            run_dir = work / 'probe'  # no cap: what the graph sends, and the scan's latency over the veth
            run_dir.mkdir()
            run = split_mission(hosts, run_dir, work / 'probe.json')
            measured = json.loads((work / 'probe.json').read_text())
            for topic, rates in sorted(measured['topics'].items()):
                figures[f'{topic}.bytes_per_s'] = rates['bytes_per_s']
                figures[f'{topic}.messages_per_s'] = rates['messages_per_s']
            figures['scan_latency_ms_p50'] = percentile(measured['scan_latency_ms'], 50)
            figures['scan_latency_ms_p99'] = percentile(measured['scan_latency_ms'], 99)
            figures['probe_run_reached'] = float(reached(run))
            smallest = float('nan')
            for rate in RATES_MBIT:
                hosts.limit_rate(f'{int(rate * 1000)}kbit')
                run_dir = work / f'rate{rate:g}'
                run_dir.mkdir()
                run = split_mission(hosts, run_dir)
                figures[f'rate_{rate:g}mbit_reached'] = float(reached(run))
                figures[f'rate_{rate:g}mbit_link_robot_to_workstation_bytes_per_s'] = \
                    run['robot_to_workstation_bytes'] / run['wall_s']
                figures[f'rate_{rate:g}mbit_link_workstation_to_robot_bytes_per_s'] = \
                    run['workstation_to_robot_bytes'] / run['wall_s']
                figures[f'rate_{rate:g}mbit_time_to_goal_s'] = float(run['summary'].get('time_to_goal_s') or
                                                                     float('nan'))
                print(f'network bench: {rate:g} Mbit/s: exit {run["exit_code"]}, '
                      f'{run["summary"].get("outcome", "no summary")}', file=sys.stderr, flush=True)
                if not reached(run):
                    break
                smallest = rate
            figures['min_rate_mbit_reached'] = smallest
        drop_reason = two_hosts.drop_unavailable_reason()
        if drop_reason:
            print(f'network bench: no loss runs: {drop_reason}', file=sys.stderr)
        else:
            for percent in LOSS_PERCENT:
                with two_hosts.TwoHosts() as hosts:
                    hosts.limit_rate('5mbit')
                    hosts.drop_randomly(percent)
                    run_dir = work / f'loss{percent}'
                    run_dir.mkdir()
                    run = split_mission(hosts, run_dir)
                    figures[f'loss_{percent}pct_reached'] = float(reached(run))
                    figures[f'loss_{percent}pct_min_clearance_m'] = float(run['summary'].get('min_clearance_m',
                                                                                             float('nan')))
                    print(f'network bench: {percent} % loss: exit {run["exit_code"]}, '
                          f'{run["summary"].get("outcome", "no summary")}', file=sys.stderr, flush=True)
    return figures


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--json', type=Path, help='write the figures here')
    parser.add_argument('--probe', type=Path, help=argparse.SUPPRESS)  # the probe inside the namespace
    args = parser.parse_args()
    if args.probe:
        probe(args.probe)
        return
    figures = bench_network()
    text = json.dumps(figures, indent=2)
    if args.json:
        args.json.write_text(text + '\n')
    print(text)


if __name__ == '__main__':
    main()
