#!/usr/bin/env python3
"""The real-NAO bridge over a slow link: /cmd_vel -> ALMotion.move latency and the sensor rates it achieves.

This kernel has no netem, so the link's latency is a TCP relay in front of the
fake NAOqi (tests/bridge/fake_naoqi.py LatencyRelay), adding the round-trip
time to every call, as Wi-Fi does; the fake serves in this process. For each
round trip the link runs for --seconds while a /cmd_vel stream of 20 Hz
(changing values, so each is forwarded) reaches RobotLink.command; the
latency of each command is the fake's receipt of the move minus the
command's hand-over to the link (one clock). Rates are what the listener
received per second against the configured 20 Hz odometry, 10 Hz joints,
scan and sonar.

    python scripts/bridge_bench.py [--round-trips-ms 0 10 20 40] [--seconds 8] [--json PATH]

Also section `bridge` of scripts/bench.py.
"""
import argparse
import json
import os
import sys
import time
from pathlib import Path

from venv_bootstrap import ensure_venv

ensure_venv()

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tests' / 'bridge'))

import numpy as np  # noqa: E402

from fake_naoqi import InProcessFakeNaoqi  # noqa: E402
from link_helpers import Recorder  # noqa: E402
from nao_foql_sim.naoqi_client import ConnectionSettings  # noqa: E402
from nao_foql_sim.naoqi_link import LinkConfig, RobotLink  # noqa: E402

COMMAND_RATE_HZ = 20.0
KINDS = ('odometry', 'joint_state', 'scan', 'sonar')


def measure(round_trip_s: float, seconds: float) -> dict:
    """Latency percentiles (ms) and achieved rates (Hz) with round_trip_s between the bridge and the robot."""
    fake = InProcessFakeNaoqi(round_trip_s=round_trip_s)
    listener = Recorder()
    connection = ConnectionSettings('127.0.0.1', fake.port, connect_timeout_s=10.0, call_timeout_s=2.0)
    link = RobotLink(LinkConfig(connection=connection, command_timeout_s=1.0), listener)
    try:
        link.connect()
        link.start()
        time.sleep(0.5)
        start_counts = {kind: listener.count(kind) for kind in KINDS}
        started = time.monotonic()
        sent = []
        index = 0
        while time.monotonic() - started < seconds:
            index += 1
            sent.append(time.monotonic())
            link.command(0.05 + 0.001 * (index % 50), 0.0, 0.0)
            time.sleep(1.0 / COMMAND_RATE_HZ)
        elapsed = time.monotonic() - started
        rates = {kind: (listener.count(kind) - start_counts[kind]) / elapsed for kind in KINDS}
        moves = sorted(call[0] for call in fake.nao.call_log() if call[1] == 'ALMotion.move' and call[0] >= started)
        # each command's latency: the first move the robot got after it was handed over
        positions = np.searchsorted(moves, sent)
        latencies = [moves[i] - t for i, t in zip(positions, sent) if i < len(moves)]
        forwarded = len(set(int(i) for i in positions if i < len(moves)))
    finally:
        link.close()
        fake.close()
    latencies_ms = 1000.0 * np.array(latencies)
    return {'cmd_to_move_p50_ms': float(np.percentile(latencies_ms, 50)),
            'cmd_to_move_p99_ms': float(np.percentile(latencies_ms, 99)),
            'moves_per_command': forwarded / len(sent),
            **{f'{kind}_hz': rate for kind, rate in rates.items()}}


def bench_bridge(round_trips_ms=(0, 10, 20, 40), seconds=8.0) -> dict:
    figures = {}
    for round_trip_ms in round_trips_ms:
        for key, value in measure(round_trip_ms / 1000.0, seconds).items():
            figures[f'rtt{round_trip_ms}ms_{key}'] = value
    return figures


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--round-trips-ms', nargs='+', type=float, default=[0, 10, 20, 40])
    parser.add_argument('--seconds', type=float, default=8.0)
    parser.add_argument('--json', type=Path)
    args = parser.parse_args()
    figures = bench_bridge([int(v) if v == int(v) else v for v in args.round_trips_ms], args.seconds)
    text = json.dumps(figures, indent=2)
    if args.json:
        args.json.write_text(text + '\n')
    print(text)
    exit_past_libqi()


def exit_past_libqi():
    """Exit 0 without interpreter teardown: libqi's threads abort it once a session has served in-process."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


if __name__ == '__main__':
    main()
