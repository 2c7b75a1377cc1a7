"""Reproduce the paper's simulation (section 4): traditional Q-learning, optimized Q-learning and FOQL on one board,
beside foql_plus (the learner beyond the paper) and the exact baseline astar (the reference row).

The robot walks the scenario's straight course from the start towards the goal, 0.01 m per laser scan (NAO at
0.1 m/s with the 10 Hz laser), until d_ro, the nearest laser return, is within the trigger distance (0.35 m).
The checkerboard is built there from the obstacle points, and every learner runs --episodes episodes with each
of --seeds seeds. The referee (breadth-first search) gives the optimum; the learners never see it.

Obstacle points (--points):
  laser    (default) the returns of a 240 deg, 0.36 deg laser at the trigger pose within --obstacle-range of
           the robot: what the planner node gets from the obstacle monitor, so the board is the one the robot
           would use (the far sides of the obstacles are not seen). The laser is taken at base_link.
  outline  the full outline of every obstacle within --obstacle-range: the true danger area.

Generated boards (--boards random:N): instead of the scenario, the N seeded problems of
nao_foql_planner.boards (1 to 5 discs, boxes, walls and L shapes on a 2.5-4 m course, their whole outlines as
obstacle points), each learner with --seeds seeds on every board; the JSON gives per learner the episodes to
an optimal path of every (board, seed) run and the fraction optimal by each checkpoint.

Example: python scripts/compare_learners.py --seeds 200 --json out.json --plot docs/img/planner
         python scripts/compare_learners.py --boards random:100 --seeds 1 --episodes 60 --checkpoints 15,25

bench_planner() is the `planner` section of scripts/bench.py.
"""
import argparse
import concurrent.futures
import contextlib
import dataclasses
import json
import math
import multiprocessing
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from nao_foql_planner.boards import random_problem
from nao_foql_planner.checkerboard import build_board
from nao_foql_planner.comparison import compare_generated_board, exact_reference, summarise, summarise_boards
from nao_foql_planner.config import PlannerConfig
from nao_foql_planner.fis import PAPER_FIS
from nao_foql_planner.learner import ALGORITHMS, PAPER_ALGORITHMS, episodes_to_optimal, run_seeds
from nao_foql_planner.planning import EXACT, PLANNERS, plan
from nao_foql_planner.plots import (plot_fis_surface, plot_memberships, plot_optimal_by, plot_path_steps, plot_paths,
                                    plot_tentative_steps)
from nao_foql_planner.referee import optimal_steps
from nao_foql_sim.scenario import Scenario, load_scenario
from progress_bars import progress

LASER_FOV_RAD = math.radians(240.0)
LASER_BEAMS = 667
LASER_RANGE_M = (0.02, 5.6)
WALK_STEP_M = 0.01


def laser_points(scenario: Scenario, xy: np.ndarray, heading: float, max_range: float) -> np.ndarray:
    """Map-frame points (N, 2) a laser at xy facing `heading` returns within max_range (and its own range limits)."""
    angles = heading + np.linspace(-LASER_FOV_RAD / 2, LASER_FOV_RAD / 2, LASER_BEAMS)
    ranges = scenario.ray_ranges(xy, angles, min(max_range, LASER_RANGE_M[1]))
    seen = np.isfinite(ranges) & (ranges >= LASER_RANGE_M[0])
    return xy + ranges[seen, None] * np.column_stack([np.cos(angles[seen]), np.sin(angles[seen])])


def trigger_pose(scenario: Scenario, trigger_distance: float) -> tuple[np.ndarray, float] | None:
    """The first pose on the straight course (WALK_STEP_M apart) whose nearest laser return is within trigger_distance, and that d_ro."""
    start, goal = np.array([scenario.start.x, scenario.start.y]), np.array(scenario.goal)
    length = float(np.hypot(*(goal - start)))
    heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    for step in range(int(length / WALK_STEP_M) + 1):
        xy = start + step * WALK_STEP_M * np.array([math.cos(heading), math.sin(heading)])
        returns = laser_points(scenario, xy, heading, trigger_distance)
        if len(returns):
            return xy, float(np.linalg.norm(returns - xy, axis=1).min())
    return None


def obstacle_points(scenario: Scenario, xy: np.ndarray, heading: float, kind: str, obstacle_range: float) -> np.ndarray:
    if kind == 'laser':
        return laser_points(scenario, xy, heading, obstacle_range)
    outline = scenario.surface_points(0.01)
    return outline[np.linalg.norm(outline - xy, axis=1) <= obstacle_range]


def avoidance_problem(scenario: Scenario, trigger_distance: float = 0.35, kind: str = 'laser',
                      obstacle_range: float = 1.5) -> tuple[np.ndarray, np.ndarray, np.ndarray, float] | None:
    """(obstacle points, robot_xy at the trigger, goal_xy, d_ro) of the scenario's first avoidance, None if nothing triggers."""
    trigger = trigger_pose(scenario, trigger_distance)
    if trigger is None:
        return None
    robot, d_ro = trigger
    goal = np.array(scenario.goal, dtype=float)
    heading = math.atan2(goal[1] - robot[1], goal[0] - robot[0])
    return obstacle_points(scenario, robot, heading, kind, obstacle_range), robot, goal, d_ro


def bench_planner(plans: int = 200, seeds: int = 200, episodes: int = 150, boards: int = 100) -> dict:
    """Speed and learning on the paper scenario (and generated boards).

    plan_ms_p50/p99 (FOQL) and, per planner, plan_ms_p50/p99.<name>: one whole plan as the node makes it
    (board, learning to a stable path or 200 episodes, path), over `plans` plans with seeds 0..; multi_seed_s:
    the wall time of seeds x episodes x the paper's three learners, multi_seed_s_jobs2 the same shared out
    over 2 processes (--jobs 2) and multi_seed_jobs2_speedup the ratio; loop_compile_s: compiling the learning
    loops into an empty numba cache (a fresh install), loop_load_s: a later start, loading them (both in a
    new process: import and warm-up); foql_plus_*: its episodes to an optimal path that stays so, over
    `seeds` seeds on the paper board and over `boards` generated boards (seed = board), the fraction
    optimal by N = 15 / 25 and the mean tentative steps of its first 15 episodes.
    """
    points, robot, goal, _ = avoidance_problem(load_scenario('paper_two_obstacles'))
    figures = {}
    for name in PLANNERS:
        times = [plan(points, robot, goal, name, max_episodes=200, seed=seed).planning_time_ms
                 for seed in range(plans)]
        figures[f'plan_ms_p50.{name}'] = float(np.percentile(times, 50))
        figures[f'plan_ms_p99.{name}'] = float(np.percentile(times, 99))
    figures['plan_ms_p50'], figures['plan_ms_p99'] = figures['plan_ms_p50.foql'], figures['plan_ms_p99.foql']
    began = time.perf_counter()
    board = build_board(points, robot, goal)
    for name in PAPER_ALGORITHMS:
        run_seeds(board, name, range(seeds), episodes)
    figures['multi_seed_s'] = time.perf_counter() - began
    began = time.perf_counter()
    for name in PAPER_ALGORITHMS:
        run_seeds(board, name, range(seeds), episodes, jobs=2)
    figures['multi_seed_s_jobs2'] = time.perf_counter() - began
    figures['multi_seed_jobs2_speedup'] = figures['multi_seed_s'] / figures['multi_seed_s_jobs2']
    figures.update(loop_start_times())
    optimum = optimal_steps(board)
    runs = run_seeds(board, 'foql_plus', range(seeds), 40)
    first = episodes_to_optimal(runs.path_steps, optimum)
    figures['foql_plus_paper_optimal_by_15_fraction'] = float(np.mean([n is not None and n <= 15 for n in first]))
    figures['foql_plus_paper_episodes_to_optimal_max'] = float(max(np.inf if n is None else n for n in first))
    figures['foql_plus_paper_tentative_steps_mean_15'] = float(runs.steps_per_episode[:, :15].mean())
    on_boards, sweeps = [], []
    for index in range(boards):
        generated = build_board(*random_problem(index))
        runs = run_seeds(generated, 'foql_plus', [index], 60)
        on_boards.append(episodes_to_optimal(runs.path_steps, optimal_steps(generated))[0])
        sweeps.append(int(runs.replay_sweeps.max()))
    figures['foql_plus_boards_optimal_by_25_fraction'] = float(np.mean([n is not None and n <= 25 for n in on_boards]))
    figures['foql_plus_boards_episodes_to_optimal_max'] = float(max(np.inf if n is None else n for n in on_boards))
    figures['foql_plus_replay_sweeps_max'] = float(max(sweeps))
    return figures


def loop_start_times() -> dict:
    """Seconds to import the learner and warm its loops up in a new process: into an empty numba cache
    (compiling), then again (loading)."""
    code = ('import time; began = time.perf_counter(); from nao_foql_planner import learning_loops; '
            'learning_loops.warm_up(); print(time.perf_counter() - began)')
    with tempfile.TemporaryDirectory(prefix='nao_foql_numba_') as cache:
        environment = {**os.environ, 'NUMBA_CACHE_DIR': cache}
        compile_s, load_s = (float(subprocess.run([sys.executable, '-c', code], env=environment, check=True,
                                                  capture_output=True, text=True).stdout) for _ in range(2))
    return {'loop_compile_s': compile_s, 'loop_load_s': load_s}


def parse_overrides(pairs: list[str]) -> dict:
    """--set name=value pairs as PlannerConfig keyword arguments, typed like the defaults."""
    defaults = {f.name: f.default for f in dataclasses.fields(PlannerConfig) if f.name in PlannerConfig.parameter_names()}
    overrides = {}
    for pair in pairs:
        name, _, text = pair.partition('=')
        if name not in defaults or not text:
            raise SystemExit(f'--set {pair!r}: expected name=value with name one of {sorted(defaults)}')
        overrides[name] = type(defaults[name])(text)
    return overrides


class ProgressBar:
    """Seeds done, as a tqdm bar on stderr shown only on a terminal (progress_bars.progress)."""

    def __init__(self, total: int):
        self.bar = progress(total=total, unit='seed')

    def advance(self, label: str, count: int = 1):
        self.bar.set_description_str(label, refresh=False)
        self.bar.update(count)


def seeds_progress(bar: ProgressBar, label: str):
    """A run_seeds progress callback (cumulative seeds done) that advances the bar by what is new."""
    reported = [0]

    def progress(done):
        bar.advance(label, done - reported[0])
        reported[0] = done
    return progress


def format_table(summary: dict, checkpoints: tuple[int, ...]) -> str:
    """The comparison on one board, a row per learner and the reference row astar (no episodes: its path)."""
    header = ['algorithm', 'median N*', 'IQR N*', 'never'] + [f'{title}@{n}' for n in checkpoints
                                                                for title in ('reach', 'optimal', 'path', 'tentative')]
    rows = [header]
    for name, block in summary['algorithms'].items():
        never = sum(value is None for value in block['episodes_to_optimal'])
        row = [name, _cell(block['median']), '-'.join(_cell(v) for v in block['iqr']), f'{never}/{summary["seeds"]}']
        for n in checkpoints:
            key = str(n)
            row += [f'{block["reach_fraction"][key]:.2f}', f'{block["optimal_fraction"][key]:.2f}',
                    _cell(block['path_steps_mean'][key], '.1f'), f'{block["tentative_steps_mean"][key]:.1f}']
        rows.append(row)
    reference = summary['reference']
    rows.append([EXACT, '0', '0-0', '0/1'] + ['1.00', '1.00', f'{reference["path_steps"]:.1f}', '0.0'] * len(checkpoints))
    return _aligned(rows)


def format_boards_table(summary: dict, checkpoints: tuple[int, ...]) -> str:
    """The comparison over generated boards, a row per learner."""
    header = ['algorithm', 'median N*', 'IQR N*', 'never'] + [f'{title}@{n}' for n in checkpoints
                                                                for title in ('optimal by', 'tentative')]
    rows = [header]
    for name, block in summary['algorithms'].items():
        never = sum(value is None for value in block['episodes_to_optimal'])
        row = [name, _cell(block['median']), '-'.join(_cell(v) for v in block['iqr']),
               f'{never}/{len(block["episodes_to_optimal"])}']
        for n in checkpoints:
            row += [f'{block["optimal_by"][str(n)]:.2f}', f'{block["tentative_steps_mean"][str(n)]:.1f}']
        rows.append(row)
    return _aligned(rows)


def _aligned(rows: list[list[str]]) -> str:
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return '\n'.join('  '.join(cell.rjust(width) for cell, width in zip(row, widths)) for row in rows)


def _cell(value, spec: str = '.0f') -> str:
    return 'never' if value is None else format(value, spec)


def parse_boards(text: str) -> int:
    """--boards random:N -> N."""
    kind, _, count = text.partition(':')
    if kind != 'random' or not count.isdigit() or int(count) < 1:
        raise argparse.ArgumentTypeError(f'expected random:N with N >= 1, got {text!r}')
    return int(count)


def write_json(path: Path, summary: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(summary, indent=1)
    path.write_text(re.sub(r'\[\s+([^\[\]{}]*?)\s+\]', lambda m: '[' + ' '.join(m.group(1).split()) + ']', text))


def compare_on_boards(args, algorithms: list[str], checkpoints: tuple[int, ...], config: PlannerConfig) -> int:
    """--boards random:N: every learner with every seed on each generated board (--jobs: boards shared out
    over processes, put back in board order)."""
    bar = ProgressBar(len(algorithms) * args.seeds * args.boards)
    work = [(index, algorithms, args.seeds, args.episodes, config) for index in range(args.boards)]
    pool = (concurrent.futures.ProcessPoolExecutor(max_workers=args.jobs, mp_context=multiprocessing.get_context('fork'))
            if args.jobs > 1 else contextlib.nullcontext())
    results = []
    with pool:
        for result in (pool.map if args.jobs > 1 else map)(compare_generated_board, *zip(*work)):
            bar.advance('boards', len(algorithms) * args.seeds)
            results.append(result)
    boards = [described for described, _ in results]
    runs = {name: [board_runs[name] for _, board_runs in results] for name in algorithms}
    summary = {'boards': f'random:{args.boards}', 'seeds': args.seeds, 'episodes': args.episodes,
               'algorithms': {name: summarise_boards(board_runs, checkpoints) for name, board_runs in runs.items()},
               'board_list': boards,
               'config': {name: getattr(config, name) for name in PlannerConfig.parameter_names()}}
    print(format_boards_table(summary, checkpoints))
    if args.json:
        write_json(args.json, summary)
    if args.plot:
        plot_optimal_by({name: block['episodes_to_optimal'] for name, block in summary['algorithms'].items()},
                        args.episodes, f'{args.boards} generated boards x {args.seeds} seeds',
                        args.plot / 'boards_optimal_by.png')
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scenario', default='paper_two_obstacles', help='shipped scenario name or YAML path')
    parser.add_argument('--boards', type=parse_boards, metavar='random:N',
                        help='the N generated boards of nao_foql_planner.boards instead of the scenario')
    parser.add_argument('--seeds', type=int, default=200, help='number of seeds (0 .. seeds-1), per board')
    parser.add_argument('--episodes', type=int, default=150)
    parser.add_argument('--algorithms', default=','.join(ALGORITHMS), help='comma-separated subset of ' + ','.join(ALGORITHMS))
    parser.add_argument('--checkpoints', default='65,95', help='episode counts N to report (the paper: 65 and 95)')
    parser.add_argument('--points', choices=('laser', 'outline'), default='laser')
    parser.add_argument('--trigger-distance', type=float, default=0.35, help='d_ro that starts the avoidance [m]')
    parser.add_argument('--obstacle-range', type=float, default=1.5, help='obstacle points within this distance of the robot [m]')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE', help='PlannerConfig override, e.g. collision=bounce')
    parser.add_argument('--jobs', type=int, default=1,
                        help='processes to share the seeds (the boards with --boards) out over; same results')
    parser.add_argument('--json', type=Path, help='write the results here')
    parser.add_argument('--plot', type=Path, help='write the figures (PNG) into this directory')
    args = parser.parse_args(argv)

    algorithms = [name.strip() for name in args.algorithms.split(',') if name.strip()]
    unknown = [name for name in algorithms if name not in ALGORITHMS]
    checkpoints = tuple(int(n) for n in args.checkpoints.split(','))
    if unknown or not algorithms:
        parser.error(f'--algorithms: unknown {unknown}, expected a subset of {list(ALGORITHMS)}')
    if args.jobs < 1:
        parser.error('--jobs must be >= 1')
    if args.seeds < 1 or args.episodes < 1 or any(not 1 <= n <= args.episodes for n in checkpoints):
        parser.error('--seeds and --episodes must be >= 1 and every checkpoint within 1..episodes')
    config = PlannerConfig(**parse_overrides(args.set))
    if args.boards:
        return compare_on_boards(args, algorithms, checkpoints, config)
    scenario = load_scenario(args.scenario)
    problem = avoidance_problem(scenario, args.trigger_distance, args.points, args.obstacle_range)
    if problem is None:
        print(f'{scenario.name}: d_ro never falls to {args.trigger_distance} m on the course: nothing to avoid', file=sys.stderr)
        return 1
    points, robot, goal, d_ro = problem
    board = build_board(points, robot, goal, config)
    optimum = optimal_steps(board)
    print(f'{scenario.name}: avoidance triggered at ({robot[0]:.2f}, {robot[1]:.2f}) with d_ro = {d_ro:.3f} m; '
          f'{len(points)} obstacle points ({args.points}); board {board.size_m[0]:.1f} m x {board.size_m[1]:.1f} m, '
          f'{board.n_states} states, {int(board.danger.sum())} in the danger area; target at '
          f'({board.state_xy([board.target])[0][0]:.2f}, {board.state_xy([board.target])[0][1]:.2f}); '
          f'optimal path {optimum} steps', file=sys.stderr)
    for warning in board.warnings:
        print(f'warning: {warning}', file=sys.stderr)
    if optimum is None:
        print('the target cannot be reached safely on this board: no comparison', file=sys.stderr)
        return 1

    bar = ProgressBar(len(algorithms) * args.seeds)
    runs = {}
    for name in algorithms:
        runs[name] = run_seeds(board, name, range(args.seeds), args.episodes, keep_paths_at=checkpoints,
                               progress=seeds_progress(bar, name), jobs=args.jobs)
    summary = {
        'scenario': scenario.name, 'optimal_steps': optimum, 'seeds': args.seeds, 'episodes': args.episodes,
        'algorithms': {name: summarise(run, optimum, checkpoints) for name, run in runs.items()},
        'reference': exact_reference(board),
        'points': args.points, 'trigger_xy': robot.round(4).tolist(), 'd_ro': round(d_ro, 4),
        'board': {'size_m': [round(v, 3) for v in board.size_m], 'states': board.n_states,
                  'danger_states': int(board.danger.sum()),
                  'start_xy': board.state_xy([board.start])[0].round(4).tolist(),
                  'target_xy': board.state_xy([board.target])[0].round(4).tolist()},
        'config': {name: getattr(config, name) for name in PlannerConfig.parameter_names()},
    }
    print(format_table(summary, checkpoints))
    if args.json:
        write_json(args.json, summary)
    if args.plot:
        plot_memberships(PAPER_FIS, args.plot / 'fig4_memberships.png')
        plot_fis_surface(PAPER_FIS, args.plot / 'fig5_fis_surface.png')
        for n in checkpoints:
            plot_paths(board, {name: run.paths_at[n][0] for name, run in runs.items()},
                       f'{scenario.name}: greedy paths after N = {n} episodes (seed {runs[algorithms[0]].seeds[0]})',
                       args.plot / f'paths_N{n}.png')
        plot_path_steps(runs, optimum, args.plot / 'fig9a_path_steps.png')
        plot_tentative_steps(runs, args.plot / 'fig9b_tentative_steps.png')
        plot_optimal_by({name: summary['algorithms'][name]['episodes_to_optimal'] for name in algorithms},
                        args.episodes, f'{scenario.name}: {args.seeds} seeds', args.plot / 'optimal_by.png')
    return 0


if __name__ == '__main__':
    sys.exit(main())
