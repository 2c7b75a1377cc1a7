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

Issue 15's ratios, against the scenario's limit (safe_path_limit.py: its shortest path keeping 0.3 m from
every true surface, on a 1 cm grid, walked at the top forward speed of 0.16 m/s; `<scenario>.limit_s` and
`.shortest_safe_m`): time_to_goal_ratio (median of the runs that reached the goal) and time_to_goal_ratio_max
(their worst), path_length_ratio (median walked length, from the true poses between the goal's acceptance and
its arrival, over the shortest safe length). The limit leaves out turning on the spot: facing_away starts
facing away from its goal, 6.3 s of turning at 0.5 rad/s.

Variants (--variants) run the same missions with other settings; their keys carry the variant after the
factor (`<scenario>.rtf<factor>.<variant>.<figure>`), the default `smoothed` none:
  smoothed  the shipped settings: the smoothed path, tracked with the 'progress' reference at 0.16 m/s
  raw       the checkerboard's cell path (foql_planner path_smoothing false), same tracker
  paper     the raw path and the paper's time reference at 0.1 m/s (the behaviour before issue 15)

    python scripts/mission_bench.py --seeds 10 [--scenarios NAME ...] [--factors 1 0] [--variants smoothed raw]
                                    [--jobs N] [--json PATH]
"""
import argparse
import concurrent.futures
import json
import queue
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

from venv_bootstrap import ensure_venv

ensure_venv()

from progress_bars import progress  # noqa: E402
from nao_foql_planner.planning import PLANNERS as ALGORITHMS  # noqa: E402
from nao_foql_sim.scenario import load_scenario, share_dir, shipped_scenarios  # noqa: E402
from ros_domains import claim_domain_id  # noqa: E402
from safe_path_limit import time_limit_s  # noqa: E402

BRINGUP = Path(__file__).resolve().parent / 'bringup.py'
FACTORS = (1.0, 0.0)
EXPECTED_EXIT = {'reached': 0, 'unreachable': 3}
VARIANTS = {
    'smoothed': (),
    'raw': ('foql_planner:path_smoothing:=false',),
    'paper': ('foql_planner:path_smoothing:=false', 'fpi_controller:reference:=time',
              'fpi_controller:walking_speed_mps:=0.1'),
    'frozen': (),   # the scenario with its moving obstacles standing where they start (frozen_scenario)
}
DEFAULT_VARIANT = 'smoothed'
MAP_UPDATE_LINE = re.compile(r'map updates: \d+, p50 ([\d.]+) ms, p99 ([\d.]+) ms')


def frozen_scenario(scenario, directory):
    """A copy of the shipped scenario whose moving obstacles stand at their first waypoint (where they are when
    their clock starts), written into directory: issue 12's reference time. Returns its path."""
    text = yaml.safe_load((share_dir() / 'scenarios' / f'{scenario}.yaml').read_text())
    for obstacle in text['obstacles']:
        motion = obstacle.pop('motion', None)
        if motion is not None:
            obstacle['x'], obstacle['y'] = motion['waypoints'][0]
            obstacle['landmark'] = False     # a moving obstacle is never one
    text['name'] = f'{scenario}_frozen'
    path = Path(directory) / f'{scenario}_frozen.yaml'
    path.write_text(yaml.safe_dump(text))
    return path


def run_mission(scenario, algorithm, seed, factor, work_dir, domain_id, timeout_s=300, variant=DEFAULT_VARIANT):
    """One bringup run; its summary, with 'exit_code' and 'map_update_ms_p99' (from the monitor's log)."""
    run_dir = Path(work_dir) / f'{scenario}_{algorithm}_{seed}_rtf{factor:g}_{variant}'
    scenario_arg = str(frozen_scenario(scenario, work_dir)) if variant == 'frozen' else scenario
    command = [sys.executable, str(BRINGUP), '--quiet', '--until-goal', '--scenario', scenario_arg, '--algorithm',
               algorithm, '--seed', str(seed), '--real-time-factor', str(factor), '--timeout', str(timeout_s),
               '--domain-id', str(domain_id), '--run-dir', str(run_dir)]
    for param in VARIANTS[variant]:
        command += ['--param', param]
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


def with_ratios(run, limit):
    """The run with issue 15's ratios against its scenario's limit (shortest safe length [m], its time at top
    speed [s]), None where they do not apply (the goal not reached, no safe path)."""
    shortest, limit_s = limit
    reached = run['exit_code'] == 0 and run.get('time_to_goal_s') is not None
    run['time_to_goal_ratio'] = run['time_to_goal_s'] / limit_s if reached and limit_s else None
    run['path_length_ratio'] = (run['walked_length_m'] / shortest if reached and shortest
                                and run.get('walked_length_m') is not None else None)
    return run


def figures(runs, expected):
    """The figures of one group of runs (see the module docstring)."""
    ok = [run for run in runs if run['exit_code'] == EXPECTED_EXIT[expected]
          and (expected != 'reached' or (run.get('reached_goal') and not run.get('collisions')))]
    time_ratios = [run['time_to_goal_ratio'] for run in runs if run.get('time_to_goal_ratio') is not None]
    length_ratios = [run['path_length_ratio'] for run in runs if run.get('path_length_ratio') is not None]
    latencies = [value for run in runs for value in run.get('alert_to_path_ms', [])]
    clearances = [run['min_clearance_m'] for run in runs if run.get('min_clearance_m') is not None]
    moving_clearances = [run['min_clearance_moving_m'] for run in runs if run.get('min_clearance_moving_m') is not None]
    return {
        'expected_rate': len(ok) / len(runs) if runs else float('nan'),
        'collisions': int(sum(run.get('collisions') or 0 for run in runs)),
        'runs_with_collisions': sum(1 for run in runs if run.get('collisions')),
        'collisions_hit_standing': int(sum(run.get('collisions_hit_standing') or 0 for run in runs)),
        'min_clearance_m': min(clearances) if clearances else float('nan'),
        'min_clearance_moving_m': min(moving_clearances) if moving_clearances else float('nan'),
        'min_clearance_moving_m_p10': percentile(moving_clearances, 10),
        'slam_rmse_m': median([run['slam_rmse_m'] for run in runs if run.get('slam_rmse_m') is not None]),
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
        'time_to_goal_ratio': median(time_ratios),
        'time_to_goal_ratio_max': max(time_ratios, default=float('nan')),
        'path_length_ratio': median(length_ratios),
        'runs': len(runs),
    }


def bench_mission(seeds=10, algorithms=ALGORITHMS, scenarios=None, factors=FACTORS, log=None, jobs=1,
                  variants=(DEFAULT_VARIANT,)):
    """Every scenario x learner x seed x factor; the flat figures (module docstring). With jobs > 1 that many
    missions run at once, each in its own ROS domain (their results are collected in the same order; at a
    real-time factor of 1 the extra load can change an outcome, so the bench's figures come from jobs = 1)."""
    scenarios = scenarios or shipped_scenarios()
    bar = progress(total=len(scenarios) * len(factors) * len(variants) * len(algorithms) * seeds, unit='mission')
    free_domains, claims = queue.Queue(), [claim_domain_id() for _ in range(jobs)]   # held until the bench ends
    for domain_id, _ in claims:
        free_domains.put(domain_id)
    limits = {scenario: time_limit_s(load_scenario(scenario)) for scenario in scenarios}

    def one(scenario, algorithm, seed, factor, work_dir, variant):
        domain_id = free_domains.get()
        try:
            run = run_mission(scenario, algorithm, seed, factor, work_dir, domain_id, variant=variant)
        finally:
            free_domains.put(domain_id)
        run.update(scenario=scenario, algorithm=algorithm, seed=seed, factor=factor, variant=variant)
        return with_ratios(run, limits[scenario])

    runs = []
    try:
        with tempfile.TemporaryDirectory(prefix='nao_foql_mission_bench_') as work_dir, \
                concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
            for scenario in scenarios:
                expected = EXPECTED_EXIT[load_scenario(scenario).expected]
                for factor, variant in ((factor, variant) for factor in factors for variant in variants):
                    futures = [pool.submit(one, scenario, algorithm, seed, factor, work_dir, variant)
                               for algorithm in algorithms for seed in range(seeds)]
                    for future in futures:
                        run = future.result()
                        bar.update()
                        runs.append(run)
                        if log is not None:
                            log.write(json.dumps(run) + '\n')
                            log.flush()
                        print(f'mission bench: {scenario} {run["algorithm"]} seed {run["seed"]} rtf {factor:g} '
                              f'{variant}: exit {run["exit_code"]} (expected {expected}), '
                              f'{run.get("time_to_goal_s") or float("nan"):.1f} s to the goal, clearance '
                              f'{run.get("min_clearance_m") or float("nan"):.3f} m: {run["last_line"][:100]}',
                              file=sys.stderr, flush=True)
    finally:
        for _, lock_file in claims:
            lock_file.close()
    return summarise(runs, limits, variants[0])


def moving_scenarios():
    """The shipped scenarios with at least one moving obstacle."""
    return [name for name in shipped_scenarios()
            if any(obstacle.motion is not None for obstacle in load_scenario(name).obstacles)]


def bench_dynamic(seeds=20, frozen_seeds=5, jobs=2, log=None):
    """Section `dynamic` of scripts/bench.py, issue 12's measure: each room with moving obstacles x `seeds` with
    the default learner (FOQL) at factor 0, and the same rooms with the bodies frozen where they start
    (`frozen_seeds`), whose time to goal is the reference; the frozen rooms' keys carry `.frozen.` (the totals are
    the moving runs'). The README's table was made this way (two mission_bench commands)."""
    rooms = moving_scenarios()
    moving = bench_mission(seeds, ('foql',), rooms, (0.0,), log, jobs)
    frozen = bench_mission(frozen_seeds, ('foql',), rooms, (0.0,), log, jobs, ('frozen',))
    return {**moving, **{key: value for key, value in frozen.items() if '.frozen.' in key}}


def summarise(runs, limits, totals_variant=DEFAULT_VARIANT):
    """The flat figures (module docstring) of runs as bench_mission records them (also read back from a
    --runs file): per scenario x factor x variant in the order met, totals over totals_variant's runs."""
    result, groups = {}, {}
    for run in runs:
        groups.setdefault((run['scenario'], run['factor'], run.get('variant', DEFAULT_VARIANT)), []).append(run)
    for scenario in dict.fromkeys(run['scenario'] for run in runs):
        result[f'{scenario}.shortest_safe_m'], result[f'{scenario}.limit_s'] = limits[scenario]
    expected_of = {scenario: load_scenario(scenario).expected for scenario in limits}
    for (scenario, factor, variant), group in groups.items():
        key = f'{scenario}.rtf{factor:g}' + ('' if variant == DEFAULT_VARIANT else f'.{variant}')
        for name, value in figures(group, expected_of[scenario]).items():
            result[f'{key}.{name}'] = value
    everything = [run for run in runs if run.get('variant', DEFAULT_VARIANT) == totals_variant]
    reached = [run for run in everything if expected_of[run['scenario']] == 'reached']
    unreachable = [run for run in everything if expected_of[run['scenario']] == 'unreachable']
    if everything:
        result.update(figures(reached, 'reached'))
        result.update({f'unreachable_{key}': value for key, value in figures(unreachable, 'unreachable').items()})
    for algorithm in dict.fromkeys(run['algorithm'] for run in everything):  # each planner's latency, everywhere
        latencies = [value for run in everything if run['algorithm'] == algorithm
                     for value in run.get('alert_to_path_ms', [])]
        result[f'{algorithm}.alert_to_path_ms_p50'] = percentile(latencies, 50)
        result[f'{algorithm}.alert_to_path_ms_p99'] = percentile(latencies, 99)
    return result


def summarise_file(*paths):
    """summarise() of --runs files (JSON lines), with the ratios computed afresh from each scenario's limit."""
    runs = [json.loads(line) for path in paths for line in Path(path).read_text().splitlines() if line.strip()]
    limits = {scenario: time_limit_s(load_scenario(scenario)) for scenario in dict.fromkeys(r['scenario'] for r in runs)}
    runs = [with_ratios(run, limits[run['scenario']]) for run in runs]
    variants = list(dict.fromkeys(run.get('variant', DEFAULT_VARIANT) for run in runs))
    return summarise(runs, limits, DEFAULT_VARIANT if DEFAULT_VARIANT in variants else variants[0])


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--scenarios', nargs='+', choices=shipped_scenarios(), metavar='NAME')
    parser.add_argument('--algorithms', nargs='+', choices=ALGORITHMS, default=list(ALGORITHMS))
    parser.add_argument('--factors', nargs='+', type=float, default=list(FACTORS))
    parser.add_argument('--json', type=Path, help='write the figures here')
    parser.add_argument('--runs', type=Path, help='append every run\'s summary here (JSON lines)')
    parser.add_argument('--jobs', type=int, default=1, help='missions at once, each in its own ROS domain')
    parser.add_argument('--variants', nargs='+', choices=list(VARIANTS), default=[DEFAULT_VARIANT],
                        help='settings to compare (module docstring)')
    parser.add_argument('--from-runs', type=Path, nargs='+', metavar='RUNS.jsonl',
                        help='run nothing: the figures of runs recorded with --runs')
    args = parser.parse_args()
    if args.jobs < 1:
        parser.error('--jobs must be >= 1')
    if args.from_runs:
        result = summarise_file(*args.from_runs)
        text = json.dumps(result, indent=2)
        if args.json:
            args.json.write_text(text + '\n')
        print(text)
        return
    log = open(args.runs, 'a') if args.runs else None
    result = bench_mission(args.seeds, tuple(args.algorithms), args.scenarios, tuple(args.factors), log, args.jobs,
                           tuple(args.variants))
    text = json.dumps(result, indent=2)
    if args.json:
        args.json.write_text(text + '\n')
    print(text)


if __name__ == '__main__':
    main()
