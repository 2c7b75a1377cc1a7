"""Section `mission` of scripts/bench.py: the whole paper mission through bringup, repeated.

Every run is `bringup.py --until-goal` headless on the paper scenario, one per
seed and algorithm, at REAL_TIME_FACTOR x real time (the simulator's default is
1; faster keeps the benchmark short, and the mission tests run at 2). Figures:
alert -> /foql/path latency as bringup receives both (p50, p99 over all plans),
the median wall time of a mission, the success rate (goal reached with no
collision) and the total number of collisions.
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

BRINGUP = Path(__file__).resolve().parent / 'bringup.py'
ALGORITHMS = ('traditional', 'optimized', 'foql')
REAL_TIME_FACTOR = 3.0


def run_mission(algorithm, seed, work_dir, domain_id, real_time_factor=REAL_TIME_FACTOR, timeout_s=300):
    """One bringup run; returns its summary (with 'exit_code')."""
    run_dir = Path(work_dir) / f'{algorithm}_{seed}'
    command = [sys.executable, str(BRINGUP), '--quiet', '--until-goal', '--algorithm', algorithm,
               '--seed', str(seed), '--real-time-factor', str(real_time_factor), '--timeout', str(timeout_s),
               '--domain-id', str(domain_id), '--run-dir', str(run_dir)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s + 60)
    summary_path = run_dir / 'summary.json'
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    summary['exit_code'] = result.returncode
    return summary


def bench_mission(seeds=20, algorithms=ALGORITHMS, real_time_factor=REAL_TIME_FACTOR):
    domain_id = 60 + os.getpid() % 30
    latencies, wall_times, successes, collisions, runs = [], [], 0, 0, 0
    with tempfile.TemporaryDirectory(prefix='nao_foql_mission_bench_') as work_dir:
        for algorithm in algorithms:
            for seed in range(seeds):
                summary = run_mission(algorithm, seed, work_dir, domain_id, real_time_factor)
                runs += 1
                run_collisions = summary.get('collisions') or 0
                collisions += run_collisions
                succeeded = summary.get('exit_code') == 0 and summary.get('reached_goal') and run_collisions == 0
                successes += bool(succeeded)
                latencies += summary.get('alert_to_path_ms', [])
                if 'wall_time_s' in summary:
                    wall_times.append(summary['wall_time_s'])
                print(f'mission bench: {algorithm} seed {seed}: {"ok" if succeeded else "FAILED"} '
                      f'({summary.get("wall_time_s", float("nan")):.1f} s)', file=sys.stderr, flush=True)
    return {
        'alert_to_path_ms_p50': float(np.percentile(latencies, 50)) if latencies else float('nan'),
        'alert_to_path_ms_p99': float(np.percentile(latencies, 99)) if latencies else float('nan'),
        'wall_time_s': statistics.median(wall_times) if wall_times else float('nan'),
        'real_time_factor': real_time_factor,
        'success_rate': successes / runs,
        'collisions': collisions,
        'runs': runs,
    }
