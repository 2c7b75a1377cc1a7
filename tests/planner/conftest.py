"""Fixtures: the paper's planning problem as compare_learners.py builds it."""
import importlib.util
from pathlib import Path

import pytest

from nao_foql_planner.checkerboard import build_board
from nao_foql_sim.scenario import load_scenario

SCRIPT = Path(__file__).resolve().parents[2] / 'scripts' / 'compare_learners.py'


@pytest.fixture(scope='session')
def compare_learners():
    spec = importlib.util.spec_from_file_location('compare_learners', SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope='session')
def paper_problem(compare_learners):
    """(obstacle points, robot_xy, goal_xy): laser returns at the pose where the avoidance starts."""
    points, robot, goal, _ = compare_learners.avoidance_problem(load_scenario('paper_two_obstacles'))
    return points, robot, goal


@pytest.fixture(scope='session')
def paper_board(paper_problem):
    return build_board(*paper_problem)
