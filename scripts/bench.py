#!/usr/bin/env python3
"""Run the project's benchmarks and write one JSON object with a section per part.

Each section comes from a `bench_<section>()` function of the part's own
library (measured medians/percentiles over repeated runs). Benchmarks never run
inside `make test`; speed targets are checked here, by reading the numbers.

    python scripts/bench.py [--only SECTION ...] --json PATH
"""
import argparse
import importlib
import json
import os
import platform
import sys
import time

from venv_bootstrap import ensure_venv

ensure_venv()

from progress_bars import progress, say  # noqa: E402

SECTIONS = {
    'planner': 'compare_learners:bench_planner',
    'fastslam': 'nao_fastslam.benchmark:bench_fastslam',
    'fpi': 'nao_fpi_controller.benchmark:bench_fpi',
    'sim': 'nao_foql_sim.simulation:bench_sim',
    'mission': 'mission_bench:bench_mission',
    'dynamic': 'mission_bench:bench_dynamic',
    'map': 'nao_foql_planner.local_map_benchmark:bench_local_map',
    'sim_lockstep': 'nao_foql_sim.lockstep_bench:bench_lockstep',
    'bridge': 'bridge_bench:bench_bridge',
    'network': 'network_bench:bench_network',
    'live_view': 'live_view_bench:bench_live_view',
}


def run_section(name):
    module_name, function_name = SECTIONS[name].split(':')
    started = time.perf_counter()
    figures = getattr(importlib.import_module(module_name), function_name)()
    bad = {key: value for key, value in figures.items()
           if not isinstance(value, (int, float)) or isinstance(value, bool)}
    if bad:
        raise TypeError(f'benchmark {name} returned non-numeric figures: {bad}')
    say(f'bench: {name} done in {time.perf_counter() - started:.1f} s: {figures}')
    return figures


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--only', nargs='+', choices=sorted(SECTIONS), metavar='SECTION',
                        help=f'run only these sections ({", ".join(SECTIONS)})')
    parser.add_argument('--json', required=True, metavar='PATH', help='where to write the JSON result')
    args = parser.parse_args()
    result = {'cpu_count': os.cpu_count(), 'python': platform.python_version()}
    with progress(args.only or list(SECTIONS), unit='section', desc='bench') as sections:
        for name in sections:
            sections.set_postfix_str(name)
            result[name] = run_section(name)
    with open(args.json, 'w') as output:
        json.dump(result, output, indent=2)
        output.write('\n')
    print(json.dumps(result, indent=2))
    if 'bridge' in result:
        from bridge_bench import exit_past_libqi
        exit_past_libqi()


if __name__ == '__main__':
    main()
