"""The learners: Eq. 5 selection, Eq. 4 update, Eq. 7 initialisation, convergence, reproducibility."""
import math
from collections import deque

import numpy as np
import pytest

from nao_foql_planner.checkerboard import board_from_grid
from nao_foql_planner.config import PlannerConfig
from nao_foql_planner.fis import PAPER_FIS
from nao_foql_planner.learner import (ALGORITHMS, QLearner, action_probabilities, episodes_to_optimal,
                                      greedy_path, initial_q, run_seeds)
from nao_foql_planner.referee import optimal_steps

FORWARD, BACKWARD, LEFT, RIGHT = range(4)


def test_boltzmann_is_eq_5_and_stable():
    q = np.array([1.0, 0.0, 2.0, -1.0])
    expected = 2.0 ** q / (2.0 ** q).sum()
    assert action_probabilities(q, 'boltzmann', 2.0) == pytest.approx(expected)
    huge = action_probabilities(np.array([1e4, 1e4 - 1, -1e4, -np.inf]), 'boltzmann', 2.0)
    assert np.all(np.isfinite(huge)) and huge.sum() == pytest.approx(1.0)
    assert huge == pytest.approx([2 / 3, 1 / 3, 0.0, 0.0])


def test_uniform_ignores_q_but_not_unavailable_moves():
    probabilities = action_probabilities(np.array([[5.0, -100.0, 0.0, -np.inf]]), 'uniform', 2.0)
    assert probabilities[0] == pytest.approx([1 / 3, 1 / 3, 1 / 3, 0.0])


def line_board(**options):
    """Three states in a row: start, middle, target; only forward/backward moves exist."""
    return board_from_grid(np.zeros((3, 1), dtype=bool), (0, 0), (2, 0), PlannerConfig(**options))


@pytest.mark.parametrize('algorithm', sorted(ALGORITHMS))
def test_update_rule_on_a_three_state_toy(algorithm):
    """Eq. 4 with gamma = 0.9 and a terminal target: whatever the random walk, episode 1 ends with
    Q(middle, forward) = 100, and episode 2 gives Q(start, forward) = 0.9 * 100."""
    learner = QLearner(line_board(), algorithm, seed=3)
    learner.run_episode()
    q = learner.q
    assert q[1, FORWARD] == 100.0
    if ALGORITHMS[algorithm].initialisation == 'zeros':
        # every earlier update saw only zeros
        assert q[0, FORWARD] == 0.0 and q[1, BACKWARD] == 0.0
    learner.run_episode()
    q = learner.q
    assert q[0, FORWARD] == pytest.approx(90.0)
    assert q[1, FORWARD] == 100.0
    assert np.isneginf(q[0, LEFT]) and np.isneginf(q[0, BACKWARD])


def test_foql_initialisation_is_eq_7():
    danger = np.zeros((5, 4), dtype=bool)
    danger[2, 1] = True
    for reading in ('state', 'move'):
        board = board_from_grid(danger, (0, 1), (4, 1), PlannerConfig(fis_danger_reading=reading))
        q = initial_q(board, 'fis')
        state = 1 * 4 + 2  # cell (1, 2): 0.141 m from the danger cell
        coords = board.board_coords()
        target = coords[board.target]
        for action, step in enumerate(([0.1, 0], [-0.1, 0], [0, 0.1], [0, -0.1])):
            progress = np.linalg.norm(coords[state] - target) - np.linalg.norm(coords[state] + step - target)
            expected = PAPER_FIS.evaluate(board.clearance[state], progress)
            if reading == 'move' and board.collides[state, action]:
                expected = -10.0
            assert q[state, action] == pytest.approx(expected)
        if reading == 'state':
            assert np.all(q[2 * 4 + 1][board.valid[2 * 4 + 1]] == -10.0)
        else:
            assert q[1 * 4 + 1, FORWARD] == -10.0
        assert np.all(np.isneginf(q[~board.valid]))


def test_greedy_ties_go_to_the_earliest_action():
    board = board_from_grid(np.zeros((3, 3), dtype=bool), (0, 1), (2, 1))
    path = greedy_path(initial_q(board, 'zeros'), board)
    assert path.reached and path.states == (1, 4, 7)


def reachable_pairs(board):
    """States the learner can stand in: reached from the start without passing the target or a collision."""
    seen, frontier = {board.start}, deque([board.start])
    while frontier:
        state = frontier.popleft()
        for action in range(4):
            nxt = board.next_state[state, action]
            if board.valid[state, action] and not board.terminal[state, action] and nxt not in seen:
                seen.add(nxt)
                frontier.append(nxt)
    return sorted(seen)


def exact_q(board):
    """Q* by value iteration: Q(s, a) = r + gamma * max Q(s', .), 0 after a terminal move."""
    q = np.where(board.valid, 0.0, -np.inf)
    for _ in range(200):
        best = q.max(axis=1)
        q = np.where(board.valid, board.reward + board.config.gamma * np.where(board.terminal, 0.0, best[board.next_state]),
                     -np.inf)
    return q


def small_board(**options):
    danger = np.zeros((4, 3), dtype=bool)
    danger[1, 1] = danger[2, 0] = True
    return board_from_grid(danger, (0, 1), (3, 1), PlannerConfig(**options))


@pytest.mark.parametrize('collision', ['terminate', 'bounce'])
@pytest.mark.parametrize('algorithm', sorted(ALGORITHMS))
def test_q_converges_to_the_exact_values(algorithm, collision):
    """Every learner ends with Q = r + gamma max Q' on what it explores.

    With the paper's k = 2 a Boltzmann learner almost never retries a move worth ~10 less than the best
    (P ~ 2^-10), so its table is exact along its greedy path only; with k = 1.01 it explores enough that
    every reachable entry converges, which shows the update itself is exact.
    """
    board = small_board(collision=collision)
    target_q = exact_q(board)
    learner = QLearner(board, algorithm, seed=1)
    for _ in range(3000):
        learner.run_episode()
    q = learner.q
    path = learner.greedy_path()
    assert path.reached and path.steps == optimal_steps(board)
    for state in path.states[:-1]:
        assert q[state].max() == pytest.approx(target_q[state].max(), abs=1e-9)
    states = reachable_pairs(board)
    if ALGORITHMS[algorithm].initialisation == 'optimistic':
        # It explores only the moves that could lie on a shorter path: the others keep their upper bound.
        assert np.all(q[states] >= target_q[states] - 1e-9)
        return
    if ALGORITHMS[algorithm].selection == 'boltzmann':
        board = small_board(collision=collision, k=1.01)
        learner = QLearner(board, algorithm, seed=1)
        for _ in range(3000):
            learner.run_episode()
        q = learner.q
    assert np.allclose(q[states], target_q[states], atol=1e-9, rtol=0)


def test_a_seed_runs_the_same_alone_or_among_others(paper_board):
    together = run_seeds(paper_board, 'foql', range(4), 30)
    alone = run_seeds(paper_board, 'foql', [2], 30)
    assert np.array_equal(together.steps_per_episode[2], alone.steps_per_episode[0])
    assert np.array_equal(together.path_steps[2], alone.path_steps[0])


def test_episode_length_respects_the_cap(paper_board):
    runs = run_seeds(paper_board, 'optimized', range(3), 20)
    assert runs.steps_per_episode.max() <= paper_board.config.max_steps_per_episode
    assert runs.steps_per_episode.min() >= 1


@pytest.mark.parametrize('seed', range(5))
def test_foql_reaches_the_target_safely_on_the_paper_board(paper_board, seed):
    learner = QLearner(paper_board, 'foql', seed)
    for _ in range(150):
        learner.run_episode()
    path = learner.greedy_path()
    assert path.reached
    assert not paper_board.danger[list(path.states)].any()


def test_episodes_to_optimal_requires_the_optimum_to_stay():
    steps = np.array([[-1, 21, 23, 21, 21], [21, 21, 21, 21, 21], [21, 21, 21, 21, -1], [-1, -1, -1, -1, -1]])
    assert episodes_to_optimal(steps, 21) == [4, 1, None, None]


def test_bad_learner_arguments():
    board = line_board()
    with pytest.raises(ValueError, match='algorithm'):
        QLearner(board, 'sarsa', 0)
    with pytest.raises(ValueError, match='seed'):
        QLearner(board, 'foql', -1)
    with pytest.raises(ValueError, match='episodes'):
        run_seeds(board, 'foql', [0], 0)
    with pytest.raises(ValueError, match='keep_paths_at'):
        run_seeds(board, 'foql', [0], 5, keep_paths_at=[6])
    with pytest.raises(ValueError, match='selection'):
        action_probabilities(np.zeros(4), 'softmax', 2.0)
    assert math.isclose(action_probabilities(np.zeros(4), 'boltzmann', 2.0).sum(), 1.0)


# --- foql_plus, the learner beyond the paper ---------------------------------------------------------------

def test_foql_plus_starts_optimistic_an_upper_bound_of_every_true_q(paper_board):
    """Q0 = target_reward * gamma^manhattan (+ FIS / 1000) >= Q* for every available move; moves into the
    danger area start at danger_q (Eq. 7 read per move)."""
    q0, target_q = initial_q(paper_board, 'optimistic'), exact_q(paper_board)
    valid = paper_board.valid
    assert np.all(q0[valid] >= target_q[valid] - 1e-9)
    assert np.all(q0[paper_board.collides] == paper_board.config.danger_q)
    ahead = paper_board.reaches  # a move onto the target is worth exactly target_reward, plus the FIS tie-break
    assert np.all(np.abs(q0[ahead] - paper_board.config.target_reward) <= 10 * 1e-3 + 1e-9)


def test_foql_plus_learns_its_path_it_does_not_start_with_it(paper_board):
    """Before any episode its greedy path is not the optimal one (the optimism ignores the obstacles); after
    its episodes it is, and every move it made satisfies Eq. 4 on what it learned (the replay's fixed point)."""
    assert not greedy_path(initial_q(paper_board, 'optimistic'), paper_board).reached
    learner = QLearner(paper_board, 'foql_plus', seed=0)
    for _ in range(15):
        learner.run_episode()
    path = learner.greedy_path()
    assert path.reached and path.steps == optimal_steps(paper_board)
    q, tried, board = learner.q, learner.tried, paper_board
    backed_up = np.where(board.terminal, board.reward, board.reward + board.config.gamma * q.max(axis=1)[board.next_state])
    assert np.allclose(q[tried], backed_up[tried], atol=1e-6)
    assert 0 < tried.sum() < board.valid.sum()  # it learned from moves it made, not from the whole table


def test_foql_plus_is_optimal_by_15_episodes_on_the_paper_board(paper_board):
    runs = run_seeds(paper_board, 'foql_plus', range(20), 40)
    first = episodes_to_optimal(runs.path_steps, optimal_steps(paper_board))
    assert all(n is not None and n <= 15 for n in first), first


def test_foql_plus_is_optimal_by_25_episodes_on_generated_boards():
    from nao_foql_planner.boards import random_problem
    from nao_foql_planner.checkerboard import build_board
    for seed in range(12):
        board = build_board(*random_problem(seed))
        runs = run_seeds(board, 'foql_plus', [seed], 40)
        first = episodes_to_optimal(runs.path_steps, optimal_steps(board))[0]
        assert first is not None and first <= 25, (seed, first)
