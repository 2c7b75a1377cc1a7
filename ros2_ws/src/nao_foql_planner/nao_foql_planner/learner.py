"""The Q-learner of the paper with pluggable action selection and Q initialisation.

All three algorithms share the update of Eq. 4 on the deterministic
checkerboard, Q(s, a) <- r + gamma * max_a' Q(s', a') (learning rate 1), with
the value of a terminal s' (target, or a collision that ends the episode)
taken as 0 because nothing follows it. They differ in two parts:

    traditional  (Table 1)  actions uniformly at random,              Q0 = 0
    optimized    (Table 2)  P(a_i|s) = k^Q(s,a_i) / sum_j k^Q(s,a_j),  Q0 = 0        (Eq. 5)
    foql         (Table 3)  as optimized,                              Q0 = FIS      (Eq. 7)

Moves that are not available (off the board with off_board='mask') hold
Q = -inf, so they get probability 0 and never win a max.

`QLearner` is one learner (one seed) on one board; `run_seeds` runs many
seeds for the experiments. Each seed draws its random numbers from its own
generator, a fixed number per episode, so a seed's run is the same in the
planner node and in the experiments. The inner loop is plain Python on lists:
one move costs about 1.4 us that way, against about 20 us for numpy calls on
4-element rows. A lock-step numpy version vectorised across seeds was tried:
it ran 200 seeds twice as fast but made a single plan 20x slower; the loop
meets both speed targets, so it is the only implementation.
"""
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from nao_foql_planner.checkerboard import ACTION_CELLS, Board


@dataclass(frozen=True)
class Algorithm:
    name: str
    selection: str
    initialisation: str


ALGORITHMS = {
    'traditional': Algorithm('traditional', selection='uniform', initialisation='zeros'),
    'optimized': Algorithm('optimized', selection='boltzmann', initialisation='zeros'),
    'foql': Algorithm('foql', selection='boltzmann', initialisation='fis'),
}
SELECTIONS = ('uniform', 'boltzmann')
INITIALISATIONS = ('zeros', 'fis')


def get_algorithm(algorithm: str | Algorithm) -> Algorithm:
    """The Algorithm for a name of ALGORITHMS (or a custom Algorithm, checked)."""
    if isinstance(algorithm, Algorithm):
        if algorithm.selection not in SELECTIONS or algorithm.initialisation not in INITIALISATIONS:
            raise ValueError(f'algorithm must combine a selection of {SELECTIONS} and an initialisation of '
                             f'{INITIALISATIONS}, got {algorithm!r}')
        return algorithm
    if algorithm not in ALGORITHMS:
        raise ValueError(f'algorithm must be one of {sorted(ALGORITHMS)}, got {algorithm!r}')
    return ALGORITHMS[algorithm]


def selection_weights(q_row: Sequence[float], selection: str, log_k: float) -> list[float]:
    """Unnormalised P(a|s) of one state's Q values; -inf marks a move that is not available.

    Eq. 5 is a softmax with temperature 1/ln k: k^Q_i / sum_j k^Q_j = exp(ln k (Q_i - max Q)) / sum_j (...),
    so subtracting the maximum keeps it finite for any Q (k = 2 and Q = 1e4 would overflow k^Q).
    """
    if selection == 'uniform':
        return [0.0 if value == -math.inf else 1.0 for value in q_row]
    top = max(q_row)
    return [math.exp((value - top) * log_k) for value in q_row]


def action_probabilities(q: np.ndarray, selection: str, k: float) -> np.ndarray:
    """P(a|s) (..., 4) of a selection rule ('uniform' or 'boltzmann' with base k) for Q values (..., 4)."""
    if selection not in SELECTIONS:
        raise ValueError(f'selection must be one of {SELECTIONS}, got {selection!r}')
    q = np.asarray(q, dtype=float)
    weights = np.array([selection_weights(row, selection, math.log(k)) for row in q.reshape(-1, 4).tolist()])
    return (weights / weights.sum(axis=1, keepdims=True)).reshape(q.shape)


def initial_q(board: Board, initialisation: str) -> np.ndarray:
    """Q0 (n_states, 4): zeros, or Eq. 7: danger_q in the danger area and the FIS output in the safe area."""
    config = board.config
    if initialisation == 'zeros':
        q = np.zeros((board.n_states, 4))
    else:
        coords = board.board_coords()
        target = board.board_coords([board.target])[0]
        moved = coords[:, None, :] + ACTION_CELLS[None] * board.cell_size
        progress = np.linalg.norm(coords - target, axis=1)[:, None] - np.linalg.norm(moved - target, axis=2)
        q = config.fis.evaluate(board.clearance[:, None], progress)
        if config.fis_danger_reading == 'state':
            q[board.danger] = config.danger_q
        else:
            q[board.collides] = config.danger_q
    q[~board.valid] = -np.inf
    return q


@dataclass(frozen=True)
class GreedyPath:
    """The path that always takes the best action (ties: the earliest in ACTIONS) from the start."""
    states: tuple[int, ...]
    outcome: str

    @property
    def reached(self) -> bool:
        return self.outcome == 'target'

    @property
    def steps(self) -> int:
        return len(self.states) - 1


def _sample(weights: list[float], draw: float) -> int:
    """Index i with probability weights[i] / sum(weights), for a draw uniform in (0, 1] (never a zero weight)."""
    threshold, cumulative = draw * sum(weights), 0.0
    for index, weight in enumerate(weights):
        cumulative += weight
        if weight > 0.0 and cumulative >= threshold:
            break
    return index


def greedy_path(q: np.ndarray, board: Board) -> GreedyPath:
    """Follow argmax Q from the start until the target ('target'), the danger area ('collision') or a repeat ('loop')."""
    return _follow(q.tolist(), board.start, _BoardLists(board))


class _BoardLists:
    """The board's transition tables as Python lists, for the per-move loops."""

    def __init__(self, board: Board):
        self.next_state = board.next_state.tolist()
        self.reward = board.reward.tolist()
        self.terminal = board.terminal.tolist()
        self.collides = board.collides.tolist()
        self.reaches = board.reaches.tolist()


def _follow(q: list[list[float]], start: int, lists: _BoardLists) -> GreedyPath:
    states, seen, state = [start], {start}, start
    while True:
        row = q[state]
        action = row.index(max(row))
        if lists.collides[state][action]:
            return GreedyPath(tuple(states), 'collision')
        state = lists.next_state[state][action]
        states.append(state)
        if lists.reaches[states[-2]][action]:
            return GreedyPath(tuple(states), 'target')
        if state in seen:
            return GreedyPath(tuple(states), 'loop')
        seen.add(state)


class QLearner:
    """One Q-learner (one seed) on one board, advanced one episode at a time."""

    def __init__(self, board: Board, algorithm: str | Algorithm, seed: int):
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f'seed must be an integer >= 0, got {seed!r}')
        self.board = board
        self.algorithm = get_algorithm(algorithm)
        self.seed = int(seed)
        self.episodes_run = 0
        self._generator = np.random.default_rng(self.seed)
        self._q = initial_q(board, self.algorithm.initialisation).tolist()
        self._lists = _BoardLists(board)

    @property
    def q(self) -> np.ndarray:
        """A copy of the Q table (n_states, 4)."""
        return np.array(self._q)

    def run_episode(self) -> int:
        """One episode from the start, Eq. 4 after every move; returns the number of moves (tentative steps)."""
        config, lists, q = self.board.config, self._lists, self._q
        cap, gamma, log_k, selection = config.max_steps_per_episode, config.gamma, math.log(config.k), self.algorithm.selection
        draws = (1.0 - self._generator.random(cap)).tolist()
        state, steps = self.board.start, 0
        for draw in draws:
            row = q[state]
            action = _sample(selection_weights(row, selection, log_k), draw)
            steps += 1
            if lists.terminal[state][action]:
                row[action] = lists.reward[state][action]
                break
            arrived = lists.next_state[state][action]
            row[action] = lists.reward[state][action] + gamma * max(q[arrived])
            state = arrived
        self.episodes_run += 1
        return steps

    def greedy_path(self) -> GreedyPath:
        """The current greedy path from the start."""
        return _follow(self._q, self.board.start, self._lists)


@dataclass(frozen=True)
class SeedRuns:
    """Learning histories of many seeds; column e is after the (e+1)-th episode."""
    algorithm: str
    seeds: tuple[int, ...]
    steps_per_episode: np.ndarray
    path_steps: np.ndarray
    paths_at: dict

    @property
    def reached(self) -> np.ndarray:
        """(S, E) whether the greedy path after each episode reaches the target without entering the danger area."""
        return self.path_steps >= 0


def run_seeds(board: Board, algorithm: str | Algorithm, seeds: Sequence[int], episodes: int,
              keep_paths_at: Sequence[int] = (), progress: Callable[[int], None] | None = None) -> SeedRuns:
    """Learn for `episodes` episodes with every seed; record the steps of each episode and the greedy path after it.

    path_steps[s, e] is the number of steps of seed s's greedy path after episode e + 1, or -1 if that
    path does not reach the target safely. paths_at[N] holds every seed's GreedyPath after N episodes.
    `progress(seeds_done)` is called after each seed.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f'episodes must be an integer >= 1, got {episodes!r}')
    seeds = tuple(seeds)
    if not seeds:
        raise ValueError('seeds must hold at least one seed, got none')
    bad = [n for n in keep_paths_at if not 1 <= n <= episodes]
    if bad:
        raise ValueError(f'keep_paths_at must lie in [1, episodes={episodes}], got {bad!r}')
    steps = np.zeros((len(seeds), episodes), dtype=int)
    path_steps = np.zeros((len(seeds), episodes), dtype=int)
    paths_at = {n: [] for n in keep_paths_at}
    for row, seed in enumerate(seeds):
        learner = QLearner(board, algorithm, seed)
        for episode in range(episodes):
            steps[row, episode] = learner.run_episode()
            path = learner.greedy_path()
            path_steps[row, episode] = path.steps if path.reached else -1
            if episode + 1 in paths_at:
                paths_at[episode + 1].append(path)
        if progress is not None:
            progress(row + 1)
    return SeedRuns(algorithm=get_algorithm(algorithm).name, seeds=seeds, steps_per_episode=steps,
                    path_steps=path_steps, paths_at=paths_at)


def episodes_to_optimal(path_steps: np.ndarray, optimal_steps: int) -> list[int | None]:
    """Per row of path_steps (S, E): the first N after which the greedy path is optimal and stays so to the end, else None."""
    optimal = np.asarray(path_steps) == optimal_steps
    stays_optimal = np.flip(np.logical_and.accumulate(np.flip(optimal, axis=1), axis=1), axis=1)
    first = []
    for row in stays_optimal:
        hits = np.flatnonzero(row)
        first.append(int(hits[0]) + 1 if len(hits) else None)
    return first
