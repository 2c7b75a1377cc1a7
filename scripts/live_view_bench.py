#!/usr/bin/env python3
"""Section `live_view` of scripts/bench.py: what the Foxglove relay costs the machine, and how late it delivers.

The whole graph runs (`bringup.py --foxglove`, the paper scenario at a real-time factor of 1, as a user
watches it) with a probe publisher beside it: a 667-beam LaserScan on /bench/scan at 10 Hz, the size and
QoS of /scan, stamped with the wall clock at its publication (the graph's /scan carries sim time, which no
client can compare with its own clock). Figures:

- `cpu_no_client_percent`: the live_view process's CPU (user + system, % of one core) over IDLE_S with no
  client connected;
- `cpu_one_client_percent`: the same over CLIENT_S with one client (scripts/foxglove_client.py) subscribed
  to every channel (every topic of the graph and /tf) and reading them; `cpu_added_percent` the difference;
- `client_bytes_per_s`, `client_messages_per_s`: what that client received (every channel);
- `scan_latency_ms_p50/p99/max`: from the probe's publication of a scan to the client receiving it (one
  host, one clock), while the client takes everything; `scan_samples`: how many scans that is;
- `cpu_one_client_scan_only_percent`, `scan_only_latency_ms_*`, `scan_only_samples`: the same with the
  client subscribed to /bench/scan alone (then the graph's topics are not read at all);
- `load_average_1min`: the machine's load at the end (the 2 cores may be shared).

    python scripts/live_view_bench.py [--json PATH]
"""
import argparse
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from venv_bootstrap import ensure_venv

ensure_venv()

from foxglove_client import FoxgloveClient  # noqa: E402
from mission_bench import percentile  # noqa: E402
from process_guard import die_with_parent  # noqa: E402
from progress_bars import progress  # noqa: E402
from ros_domains import claim_domain_id  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
BRINGUP = REPO / 'scripts' / 'bringup.py'
IDLE_S = 15.0
CLIENT_S = 30.0
SCAN_PUBLISHER = '''
import time, rclpy
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import LaserScan
rclpy.init(); node = rclpy.create_node("bench_scan")
publisher = node.create_publisher(LaserScan, "/bench/scan", qos_profile_sensor_data)
scan = LaserScan(); scan.header.frame_id = "laser"; scan.ranges = [1.5] * 667; scan.range_max = 5.6
def tick():
    now = time.time_ns(); scan.header.stamp.sec, scan.header.stamp.nanosec = divmod(now, 1_000_000_000)
    publisher.publish(scan)
node.create_timer(0.1, tick)
rclpy.spin(node)
'''


def free_port():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def cpu_seconds(pid):
    """User + system CPU time of a process so far [s]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def live_view_pid(run_dir, timeout=60.0):
    marker = f'ROS_LOG_DIR={run_dir / "ros_log"}'.encode()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for entry in Path('/proc').iterdir():
            try:
                if entry.name.isdigit() and b'nao_live_view.live_view_node' in (entry / 'cmdline').read_bytes() \
                        and marker in (entry / 'environ').read_bytes().split(b'\0'):
                    return int(entry.name)
            except OSError:
                continue
        time.sleep(0.2)
    raise RuntimeError('the live_view process did not start')


def cpu_percent(pid, seconds, client=None, tick=None):
    """CPU % of one core used by pid over `seconds` of wall time (reading client meanwhile, if any)."""
    began, used = time.monotonic(), cpu_seconds(pid)
    with progress(total=round(seconds), unit='s', leave=False, desc='live_view cpu') as bar:
        while (elapsed := time.monotonic() - began) < seconds:
            if client is None:
                time.sleep(0.1)
            else:
                message = client.poll(0.05)
                if message is not None and tick is not None:
                    tick(message)
            bar.update(int(elapsed) - bar.n)
    return 100.0 * (cpu_seconds(pid) - used) / (time.monotonic() - began)


def bench_live_view() -> dict:
    port = free_port()
    domain_id, domain_lock = claim_domain_id()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    with domain_lock, tempfile.TemporaryDirectory(prefix='nao_foql_live_view_bench_') as work:
        run_dir = Path(work) / 'run'
        env['ROS_LOG_DIR'] = str(Path(work) / 'log')
        bringup = subprocess.Popen(
            [sys.executable, str(BRINGUP), '--quiet', '--foxglove', '--foxglove-port', str(port), '--domain-id',
             str(domain_id), '--real-time-factor', '1', '--run-dir', str(run_dir), '--timeout', '600'],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, preexec_fn=die_with_parent)
        scans = subprocess.Popen([sys.executable, '-c', SCAN_PUBLISHER], env=env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL, preexec_fn=die_with_parent)
        try:
            pid = live_view_pid(run_dir)
            watcher = FoxgloveClient(f'ws://127.0.0.1:{port}', timeout=90.0)
            watcher.wait_for_channels(['/scan', '/slam/pose', '/foql/path', '/bench/scan'], timeout=90.0)
            watcher.close()
            figures = {'cpu_no_client_percent': cpu_percent(pid, IDLE_S)}
            client = FoxgloveClient(f'ws://127.0.0.1:{port}', timeout=30.0)
            client.wait_for_channels(['/bench/scan'], timeout=30.0)
            client.subscribe(*client.channels)
            latencies, totals = [], {'bytes': 0, 'messages': 0}

            def tick(message):
                totals['bytes'] += len(message.payload)
                totals['messages'] += 1
                if message.topic == '/bench/scan':
                    sec, nanosec = struct.unpack_from('<iI', message.payload, 4)
                    latencies.append((message.received_ns - (sec * 1_000_000_000 + nanosec)) * 1e-6)

            cpu_percent(pid, 3.0, client, lambda m: None)        # the relay's subscriptions settle
            figures['cpu_one_client_percent'] = cpu_percent(pid, CLIENT_S, client, tick)
            everything, latencies = latencies, []
            client.unsubscribe_all()
            client.subscribe('/bench/scan')
            cpu_percent(pid, 1.0, client, lambda m: None)
            figures['cpu_one_client_scan_only_percent'] = cpu_percent(pid, CLIENT_S, client, tick)
            client.close()
        finally:
            for process in (scans, bringup):
                process.send_signal(signal.SIGINT)
                try:
                    process.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    process.kill()
    figures['cpu_added_percent'] = figures['cpu_one_client_percent'] - figures['cpu_no_client_percent']
    figures.update(client_bytes_per_s=totals['bytes'] / CLIENT_S, client_messages_per_s=totals['messages'] / CLIENT_S,
                   scan_latency_ms_p50=percentile(everything, 50), scan_latency_ms_p99=percentile(everything, 99),
                   scan_latency_ms_max=max(everything), scan_samples=len(everything),
                   scan_only_latency_ms_p50=percentile(latencies, 50),
                   scan_only_latency_ms_p99=percentile(latencies, 99), scan_only_latency_ms_max=max(latencies),
                   scan_only_samples=len(latencies), load_average_1min=os.getloadavg()[0])
    return figures


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--json', type=Path, help='write the figures here')
    args = parser.parse_args()
    figures = bench_live_view()
    text = json.dumps(figures, indent=2)
    if args.json:
        args.json.write_text(text + '\n')
    print(text)


if __name__ == '__main__':
    main()
