#!/usr/bin/env python3
"""Section `mission` of scripts/bench.py: whole missions through bringup, per scenario, learner, seed and speed.

Every run is `bringup.py --until-goal` headless, one per shipped scenario x learner x seed x real-time factor
(1, and 0 = as fast as the graph allows: the simulator runs in lockstep with /cmd_vel). A run has the
expected outcome when it ends as its scenario says (`expected` in the scenario file): `reached` is exit code
0 (the true pose at the goal, no collision), `unreachable` is exit code 3 (bringup: goal unreachable: ...).

Figures per scenario and factor (keys `<scenario>.rtf<factor>.<figure>`): expected_rate, collisions (robot
into something), min_clearance_m (true pose to obstacle surfaces, the worst run), time_to_goal_s (median sim
time from the goal's acceptance to its arrival, runs that reached it), end_time_s (median sim time of the runs that ended as unreachable),
alert_to_path_ms_p50/p99 (from the alert's publication to bringup receiving its path: the plan, the planner's
queue and two DDS hops),
map_update_ms_p99 (the obstacle monitor's own measure of its map updates, worst run), safety_stops (runs in
which the safety stop fired on an obstacle), runs. Totals over everything carry no scenario prefix;
`<algorithm>.alert_to_path_ms_p50/p99` are each planner's over all its runs.

    python scripts/mission_bench.py --seeds 10 [--scenarios NAME ...] [--factors 1 0] [--jobs N] [--json PATH]
"""
import argparse
import concurrent.futures
import json
import os
import queue
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from venv_bootstrap import ensure_venv

ensure_venv()

from progress_bars import progress  # noqa: E402
from nao_foql_planner.planning import PLANNERS as ALGORITHMS  # noqa: E402
from nao_foql_sim.scenario import load_scenario, shipped_scenarios  # noqa: E402

BRINGUP = Path(__file__).resolve().parent / 'bringup.py'
FACTORS = (1.0, 0.0)
EXPECTED_EXIT = {'reached': 0, 'unreachable': 3}
MAP_UPDATE_LINE = re.compile(r'map updates: \d+, p50 ([\d.]+) ms, p99 ([\d.]+) ms')


def run_mission(scenario, algorithm, seed, factor, work_dir, domain_id, timeout_s=300):
    """One bringup run; its summary, with 'exit_code' and 'map_update_ms_p99' (from the monitor's log)."""
    run_dir = Path(work_dir) / f'{scenario}_{algorithm}_{seed}_rtf{factor:g}'
    command = [sys.executable, str(BRINGUP), '--quiet', '--until-goal', '--scenario', scenario, '--algorithm',
               algorithm, '--seed', str(seed), '--real-time-factor', str(factor), '--timeout', str(timeout_s),
               '--domain-id', str(domain_id), '--run-dir', str(run_dir)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s + 120)
    summary_path = run_dir / 'summary.json'
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    summary['exit_code'] = result.returncode
    summary['last_line'] = result.stdout.strip().splitlines()[-1] if result.stdout.strip() else ''
    monitor_log = run_dir / 'obstacle_monitor.log'
    found = MAP_UPDATE_LINE.findall(monitor_log.read_text()) if monitor_log.exists() else []
    summary['map_update_ms_p99'] = float(found[-1][1]) if found else float('nan')
    return summary


def percentile(values, q):
    return float(np.percentile(values, q)) if values else float('nan')


def median(values):
    return float(statistics.median(values)) if values else float('nan')


def figures(runs, expected):
    """The figures of one group of runs (see the module docstring)."""
    ok = [run for run in runs if run['exit_code'] == EXPECTED_EXIT[expected]
          and (expected != 'reached' or (run.get('reached_goal') and not run.get('collisions')))]
    latencies = [value for run in runs for value in run.get('alert_to_path_ms', [])]
    clearances = [run['min_clearance_m'] for run in runs if run.get('min_clearance_m') is not None]
    return {
        'expected_rate': len(ok) / len(runs) if runs else float('nan'),
        'collisions': int(sum(run.get('collisions') or 0 for run in runs)),
        'min_clearance_m': min(clearances) if clearances else float('nan'),
        'time_to_goal_s': median([run['time_to_goal_s'] for run in runs if run['exit_code'] == 0
                                  and run.get('time_to_goal_s') is not None]),
        'end_time_s': median([run['sim_time_s'] for run in runs if run['exit_code'] == 3
                              and run.get('sim_time_s') is not None]),
        'alert_to_path_ms_p50': percentile(latencies, 50),
        'alert_to_path_ms_p99': percentile(latencies, 99),
        'map_update_ms_p99': max((run['map_update_ms_p99'] for run in runs
                                  if run['map_update_ms_p99'] == run['map_update_ms_p99']), default=float('nan')),
        'safety_stops': sum(1 for run in runs if any(stop['reason'] == 'obstacle'
                                                     for stop in run.get('safety_stops', []))),
        'runs': len(runs),
    }


def bench_mission(seeds=10, algorithms=ALGORITHMS, scenarios=None, factors=FACTORS, log=None, jobs=1):
    """Every scenario x learner x seed x factor; the flat figures (module docstring). With jobs > 1 that many
    missions run at once, each in its own ROS domain (their results are collected in the same order; at a
    real-time factor of 1 the extra load can change an outcome, so the bench's figures come from jobs = 1)."""
    scenarios = scenarios or shipped_scenarios()
    bar = progress(total=len(scenarios) * len(factors) * len(algorithms) * seeds, unit='mission')
    free_domains = queue.Queue()
    for offset in range(jobs):
        free_domains.put(60 + (os.getpid() + 7 * offset) % 30)
    result, everything = {}, []

    def one(scenario, algorithm, seed, factor, work_dir):
        domain_id = free_domains.get()
        try:
            run = run_mission(scenario, algorithm, seed, factor, work_dir, domain_id)
        finally:
            free_domains.put(domain_id)
        run.update(scenario=scenario, algorithm=algorithm, seed=seed, factor=factor)
        return run

    with tempfile.TemporaryDirectory(prefix='nao_foql_mission_bench_') as work_dir, \
            concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        for scenario in scenarios:
            expected = load_scenario(scenario).expected
            for factor in factors:
                futures = [pool.submit(one, scenario, algorithm, seed, factor, work_dir)
                           for algorithm in algorithms for seed in range(seeds)]
                runs = []
                for future in futures:
                    run = future.result()
                    bar.update()
                    runs.append(run)
                    if log is not None:
                        log.write(json.dumps(run) + '\n')
                        log.flush()
                    print(f'mission bench: {scenario} {run["algorithm"]} seed {run["seed"]} rtf {factor:g}: exit '
                          f'{run["exit_code"]} (expected {EXPECTED_EXIT[expected]}), '
                          f'{run.get("sim_time_s") or float("nan"):.1f} s sim, clearance '
                          f'{run.get("min_clearance_m") or float("nan"):.3f} m: {run["last_line"][:100]}',
                          file=sys.stderr, flush=True)
                for name, value in figures(runs, expected).items():
                    result[f'{scenario}.rtf{factor:g}.{name}'] = value
                everything += [(run, expected) for run in runs]
    reached = [run for run, expected in everything if expected == 'reached']
    unreachable = [run for run, expected in everything if expected == 'unreachable']
    totals = {**figures(reached, 'reached'), **{f'unreachable_{key}': value for key, value in
                                                 figures(unreachable, 'unreachable').items()}} if everything else {}
    result.update(totals)
    for algorithm in algorithms:  # the planning latency of each planner, over every scenario and factor
        latencies = [value for run, _ in everything if run['algorithm'] == algorithm
                     for value in run.get('alert_to_path_ms', [])]
        result[f'{algorithm}.alert_to_path_ms_p50'] = percentile(latencies, 50)
        result[f'{algorithm}.alert_to_path_ms_p99'] = percentile(latencies, 99)
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--scenarios', nargs='+', choices=shipped_scenarios(), metavar='NAME')
    parser.add_argument('--algorithms', nargs='+', choices=ALGORITHMS, default=list(ALGORITHMS))
    parser.add_argument('--factors', nargs='+', type=float, default=list(FACTORS))
    parser.add_argument('--json', type=Path, help='write the figures here')
    parser.add_argument('--runs', type=Path, help='append every run\'s summary here (JSON lines)')
    parser.add_argument('--jobs', type=int, default=1, help='missions at once, each in its own ROS domain')
    args = parser.parse_args()
    if args.jobs < 1:
        parser.error('--jobs must be >= 1')
    log = open(args.runs, 'a') if args.runs else None
    result = bench_mission(args.seeds, tuple(args.algorithms), args.scenarios, tuple(args.factors), log, args.jobs)
    text = json.dumps(result, indent=2)
    if args.json:
        args.json.write_text(text + '\n')
    print(text)


if __name__ == '__main__':
    main()
