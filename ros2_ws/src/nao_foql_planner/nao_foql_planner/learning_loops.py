"""The learner's per-move loops, compiled by numba: one implementation, used by every algorithm.

They work on the board's (n_states, 4) tables and the Q table in place. The
arithmetic is the pure-Python loop's, operation for operation (the same sum
order in the sampling, the same exp), so a seed gives the same episodes and
paths as before the loops were compiled (tests/planner/test_learning_loops.py
checks them against a record of the Python loop).

numba caches the machine code next to this file (__pycache__, or
NUMBA_CACHE_DIR); the first call after an install or an edit of this file
compiles it (measured by `scripts/bench.py --only planner`: loop_compile_s),
later starts load the cache. `warm_up()` pays that at node start, not at the
first obstacle.
"""
import math

import numpy as np
from numba import njit

UNIFORM, BOLTZMANN, GREEDY = 0, 1, 2
"""Selection codes: P(a|s) uniform over the available moves, Eq. 5, or the best move (ties at random)."""
TARGET, COLLISION, LOOP = 0, 1, 2
"""Greedy path outcomes."""


@njit(cache=True)
def _choose(row, selection, log_k, draw, weights):
    """Index i with probability weights[i] / sum(weights) for a draw in (0, 1]; weights of `selection` for `row`."""
    top = row[0]
    for index in range(1, 4):
        if row[index] > top:
            top = row[index]
    for index in range(4):
        value = row[index]
        if selection == UNIFORM:
            weights[index] = 0.0 if value == -math.inf else 1.0
        elif selection == BOLTZMANN:
            weights[index] = math.exp((value - top) * log_k)
        else:
            weights[index] = 1.0 if value == top else 0.0
    total = 0.0
    for index in range(4):
        total += weights[index]
    threshold, cumulative = draw * total, 0.0
    for index in range(4):
        cumulative += weights[index]
        if weights[index] > 0.0 and cumulative >= threshold:
            return index
    return 3


@njit(cache=True)
def _row_max(q, state):
    top = q[state, 0]
    for index in range(1, 4):
        if q[state, index] > top:
            top = q[state, index]
    return top


@njit(cache=True)
def run_episode(q, next_state, reward, terminal, draws, start, selection, log_k, gamma, tried, order, n_tried,
                replay_new_moves, tolerance, max_sweeps):
    """One episode from `start`, Eq. 4 (learning rate 1) after every move, one draw per move.

    Every move not tried before is appended to `order` (as state * 4 + action) and marked in `tried`: the
    learned model. With replay_new_moves, each such move is followed by the replay of the whole model to
    its fixed point (`replay`). Returns (moves made, new n_tried, the most sweeps one replay took).
    """
    weights = np.empty(4)
    state, steps, most_sweeps = start, 0, 0
    for draw in draws:
        action = _choose(q[state], selection, log_k, draw, weights)
        steps += 1
        new_move = not tried[state, action]
        if new_move:
            tried[state, action] = True
            order[n_tried] = state * 4 + action
            n_tried += 1
        ended = terminal[state, action]
        arrived = next_state[state, action]
        if ended:
            q[state, action] = reward[state, action]
        else:
            q[state, action] = reward[state, action] + gamma * _row_max(q, arrived)
        if new_move and replay_new_moves:
            most_sweeps = max(most_sweeps, replay(q, next_state, reward, terminal, order, n_tried, gamma,
                                                  tolerance, max_sweeps))
        if ended:
            break
        state = arrived
    return steps, n_tried, most_sweeps


@njit(cache=True)
def replay(q, next_state, reward, terminal, order, n_tried, gamma, tolerance, max_sweeps):
    """Planning backups (Dyna-Q, learning rate 1): Eq. 4 on every remembered move, newest first, swept until no
    Q value changes by more than `tolerance` (the Bellman fixed point of the learned model) or max_sweeps.
    Returns the number of sweeps."""
    for sweep in range(max_sweeps):
        change = 0.0
        for k in range(n_tried - 1, -1, -1):
            state, action = order[k] // 4, order[k] % 4
            if terminal[state, action]:
                value = reward[state, action]
            else:
                value = reward[state, action] + gamma * _row_max(q, next_state[state, action])
            change = max(change, abs(value - q[state, action]))
            q[state, action] = value
        if change <= tolerance:
            return sweep + 1
    return max_sweeps


@njit(cache=True)
def follow(q, next_state, collides, reaches, start):
    """The greedy path from `start` (ties: the earliest action): (states, outcome), outcome TARGET, COLLISION
    or LOOP (a state repeats)."""
    n_states = q.shape[0]
    states = np.empty(n_states + 1, dtype=np.int64)
    seen = np.zeros(n_states, dtype=np.bool_)
    states[0], seen[start], state, length = start, True, start, 1
    while True:
        action = 0
        for index in range(1, 4):
            if q[state, index] > q[state, action]:
                action = index
        if collides[state, action]:
            return states[:length], COLLISION
        arrived = next_state[state, action]
        states[length] = arrived
        length += 1
        if reaches[state, action]:
            return states[:length], TARGET
        if seen[arrived]:
            return states[:length], LOOP
        seen[arrived] = True
        state = arrived


def warm_up():
    """Compile (or load from the cache) every loop on a two-state board, so the first plan does not pay it."""
    q = np.zeros((2, 4))
    next_state = np.array([[1, 0, 0, 0], [1, 1, 1, 1]], dtype=np.int64)
    reward = np.array([[100.0, 0, 0, 0], [0, 0, 0, 0]])
    terminal = np.array([[True, False, False, False], [False] * 4])
    tried, order = np.zeros((2, 4), dtype=np.bool_), np.zeros(8, dtype=np.int64)
    for selection in (UNIFORM, BOLTZMANN, GREEDY):
        for replay_new_moves in (False, True):
            tried[:] = False
            run_episode(q, next_state, reward, terminal, np.ones(2), 0, selection, math.log(2.0), 0.9, tried, order,
                        0, replay_new_moves, 1e-9, 10)
    replay(q, next_state, reward, terminal, order, 1, 0.9, 1e-9, 10)
    follow(q, next_state, terminal, terminal, 0)
