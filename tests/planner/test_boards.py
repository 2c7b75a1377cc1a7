"""The generated avoidance problems: deterministic per seed, varied, and each a real avoidance problem."""
import collections

import numpy as np
import pytest
from scipy.spatial import cKDTree

from nao_foql_planner import boards
from nao_foql_planner.checkerboard import build_board
from nao_foql_planner.referee import optimal_steps


def test_a_seed_gives_the_same_problem_and_two_seeds_differ():
    first, again, other = boards.random_problem(7), boards.random_problem(7), boards.random_problem(8)
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a, b)
    assert first[0].shape != other[0].shape or not np.array_equal(first[0], other[0])


@pytest.mark.parametrize('seed', range(40))
def test_every_problem_blocks_the_course_and_has_a_safe_path(seed):
    points, robot, goal = boards.random_problem(seed)
    assert robot.tolist() == [0.0, 0.0] and goal[1] == 0.0 and boards.COURSE_M[0] <= goal[0] <= boards.COURSE_M[1]
    tree = cKDTree(points)
    course = np.column_stack([np.linspace(0.0, goal[0], 200), np.zeros(200)])
    assert tree.query(course)[0].min() <= 0.3  # the straight course meets the danger area
    assert tree.query(robot)[0] > 0.3 and tree.query(goal)[0] > 0.3
    board = build_board(points, robot, goal)
    assert not board.warnings and optimal_steps(board) is not None


def test_the_draws_are_varied():
    """Over 200 draws: every shape, every obstacle count, and outline points 0.02 m apart at most."""
    rng = np.random.default_rng(0)
    shapes, counts = collections.Counter(), collections.Counter()
    for _ in range(200):
        points, _robot, _goal, drawn = boards.draw_problem(rng)
        shapes.update(drawn)
        counts[len(drawn)] += 1
        gaps = cKDTree(points).query(points, k=2)[0][:, 1]
        assert gaps.max() <= boards.OUTLINE_SPACING_M + 1e-9
    assert set(shapes) == set(boards.SHAPES) and set(counts) == {1, 2, 3, 4, 5}


def test_a_bad_seed_is_refused():
    for seed in (-1, 1.5, True):
        with pytest.raises(ValueError, match='seed'):
            boards.random_problem(seed)
