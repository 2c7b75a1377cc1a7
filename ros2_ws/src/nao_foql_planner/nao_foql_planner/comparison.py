"""Statistics of a learner comparison over many seeds (the numbers of the paper's Fig. 9 and section 4)."""
import time

import numpy as np

from nao_foql_planner.boards import random_problem
from nao_foql_planner.checkerboard import build_board
from nao_foql_planner.config import PlannerConfig
from nao_foql_planner.exact import astar_path
from nao_foql_planner.learner import SeedRuns, episodes_to_optimal, run_seeds
from nao_foql_planner.referee import optimal_steps


def quantile_or_none(values: list[float], q: float) -> float | None:
    """The q-quantile of values (inverted CDF: an observed value), None if it is infinite (a 'never')."""
    value = float(np.quantile(np.asarray(values, dtype=float), q, method='inverted_cdf'))
    return None if np.isinf(value) else value


def summarise(runs: SeedRuns, optimal_steps: int, checkpoints: tuple[int, ...]) -> dict:
    """The per-algorithm block of compare_learners' JSON.

    episodes_to_optimal: per seed, the first N after which the greedy path is optimal and stays so (None: never);
    median and iqr count a never as infinitely late (median None if more than half never);
    at each checkpoint N: reach_fraction (greedy path reaches the target without entering the danger area),
    optimal_fraction, path_steps_mean (mean greedy path steps among the seeds that reach; None if none),
    tentative_steps_mean (mean steps per episode over the first N episodes, Fig. 9b).
    """
    episodes = runs.path_steps.shape[1]
    bad = [n for n in checkpoints if not 1 <= n <= episodes]
    if bad:
        raise ValueError(f'checkpoints must lie in [1, {episodes}] (the episodes run), got {bad!r}')
    first = episodes_to_optimal(runs.path_steps, optimal_steps)
    late = [np.inf if n is None else n for n in first]
    block = {'episodes_to_optimal': first, 'median': quantile_or_none(late, 0.5),
             'iqr': [quantile_or_none(late, 0.25), quantile_or_none(late, 0.75)],
             'reach_fraction': {}, 'optimal_fraction': {}, 'path_steps_mean': {}, 'tentative_steps_mean': {}}
    for n in checkpoints:
        steps = runs.path_steps[:, n - 1]
        reached = steps >= 0
        key = str(n)
        block['reach_fraction'][key] = float(reached.mean())
        block['optimal_fraction'][key] = float((steps == optimal_steps).mean())
        block['path_steps_mean'][key] = float(steps[reached].mean()) if reached.any() else None
        block['tentative_steps_mean'][key] = float(runs.steps_per_episode[:, :n].mean())
    return block


def summarise_boards(runs: list[tuple[SeedRuns, int]], checkpoints: tuple[int, ...]) -> dict:
    """The per-algorithm block of compare_learners' JSON over many boards: runs holds (SeedRuns, optimal
    steps) per board.

    episodes_to_optimal: per (board, seed) run, boards first; median and iqr as in summarise; at each
    checkpoint N: optimal_by (the fraction of runs optimal by N and staying so), reach_fraction and
    tentative_steps_mean (mean steps per episode over the first N episodes, over every run).
    """
    first = [n for run, optimum in runs for n in episodes_to_optimal(run.path_steps, optimum)]
    late = [np.inf if n is None else n for n in first]
    steps = np.vstack([run.steps_per_episode for run, _ in runs])
    reached = np.vstack([run.reached for run, _ in runs])
    bad = [n for n in checkpoints if not 1 <= n <= steps.shape[1]]
    if bad:
        raise ValueError(f'checkpoints must lie in [1, {steps.shape[1]}] (the episodes run), got {bad!r}')
    return {'episodes_to_optimal': first, 'median': quantile_or_none(late, 0.5),
            'iqr': [quantile_or_none(late, 0.25), quantile_or_none(late, 0.75)],
            'optimal_by': {str(n): float(np.mean(np.array(late) <= n)) for n in checkpoints},
            'reach_fraction': {str(n): float(reached[:, n - 1].mean()) for n in checkpoints},
            'tentative_steps_mean': {str(n): float(steps[:, :n].mean()) for n in checkpoints}}


def exact_reference(board) -> dict:
    """The exact baseline on a board, the reference row of a comparison: its path length and A*'s time."""
    began = time.perf_counter()
    states = astar_path(board)
    return {'algorithm': 'astar', 'path_steps': None if states is None else len(states) - 1,
            'plan_ms': (time.perf_counter() - began) * 1e3}


def compare_generated_board(index: int, algorithms: list[str], seeds: int, episodes: int,
                            config: PlannerConfig = PlannerConfig()) -> tuple[dict, dict]:
    """Generated board `index` (boards.random_problem): (its description with astar's time, {learner:
    (SeedRuns of seeds 0..seeds-1, optimal steps)}). A module function, so processes can share boards out."""
    board = build_board(*random_problem(index, config), config)
    optimum = optimal_steps(board)
    reference = exact_reference(board)
    if reference['path_steps'] != optimum:
        raise AssertionError(f'board {index}: astar {reference["path_steps"]}, referee {optimum}')
    described = {'seed': index, 'states': board.n_states, 'danger_states': int(board.danger.sum()),
                 'optimal_steps': optimum, 'astar_plan_ms': round(reference['plan_ms'], 3)}
    return described, {name: (run_seeds(board, name, range(seeds), episodes), optimum) for name in algorithms}
