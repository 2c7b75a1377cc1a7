"""The compiled learning loops give, seed for seed, the episodes and paths the pure-Python loop gave.

data/paper_learners_golden.json was recorded with the pure-Python loop (commit 03395cd) on the paper
scenario's board: 12 seeds x 120 episodes of every paper learner under the paper's episode rules and under
bounce / off-board-danger / move reading, and the whole plan() of 6 seeds each.
"""
import json
from pathlib import Path

import numpy as np
import pytest

from nao_foql_planner.checkerboard import build_board
from nao_foql_planner.config import PlannerConfig
from nao_foql_planner.learner import PAPER_ALGORITHMS, run_seeds
from nao_foql_planner.planning import plan

GOLDEN = json.loads((Path(__file__).parent / 'data' / 'paper_learners_golden.json').read_text())
CONFIGS = {'paper': PlannerConfig(),
           'bounce_danger': PlannerConfig(collision='bounce', off_board='danger', fis_danger_reading='move')}
PROBLEM = (np.array(GOLDEN['points']), np.array(GOLDEN['robot']), np.array(GOLDEN['goal']))


@pytest.mark.parametrize('config_name', sorted(CONFIGS))
@pytest.mark.parametrize('algorithm', PAPER_ALGORITHMS)
def test_every_episode_and_greedy_path_is_the_python_loops(algorithm, config_name):
    board = build_board(*PROBLEM, CONFIGS[config_name])
    runs = run_seeds(board, algorithm, range(12), 120)
    recorded = GOLDEN['runs'][f'{config_name}/{algorithm}']
    assert runs.steps_per_episode.tolist() == recorded['steps']
    assert runs.path_steps.tolist() == recorded['path_steps']


@pytest.mark.parametrize('algorithm', PAPER_ALGORITHMS)
def test_plans_are_the_python_loops(algorithm):
    for seed in range(6):
        result = plan(*PROBLEM, algorithm, max_episodes=200, seed=seed)
        recorded = GOLDEN['plans'][f'{algorithm}/{seed}']
        assert result.steps_per_episode == recorded['steps']
        assert result.path_xy.tolist() == recorded['path_xy']
