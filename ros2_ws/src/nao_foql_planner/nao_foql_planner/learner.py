"""The Q-learner of the paper with pluggable action selection, Q initialisation and planning backups.

All algorithms share the update of Eq. 4 on the deterministic checkerboard,
Q(s, a) <- r + gamma * max_a' Q(s', a') (learning rate 1), with the value of a
terminal s' (target, or a collision that ends the episode) taken as 0 because
nothing follows it. They differ in three parts:

    traditional  (Table 1)  actions uniformly at random,              Q0 = 0,   no planning
    optimized    (Table 2)  P(a_i|s) = k^Q(s,a_i) / sum_j k^Q(s,a_j),  Q0 = 0,   no planning   (Eq. 5)
    foql         (Table 3)  as optimized,                              Q0 = FIS, no planning   (Eq. 7)
    foql_plus    (beyond the paper) the best move (ties at random),    Q0 = optimistic + FIS,
                 after every move not made before, Eq. 4 replayed on every remembered move (Dyna-Q)

foql_plus is FOQL made to converge on a deterministic board. Its Q0 is the
"unvisited = goal" optimism of Koenig and Simmons (1993) tightened by the
grid: an untried move into the safe area is worth what it would be worth if
a straight run of cells led from it to the target, target_reward * gamma^m
with m the Manhattan distance in cells, an upper bound of its true Q (no path
is shorter); Eq. 7's danger reading per move gives a move into the danger
area danger_q, as FOQL's 'move' reading does; and the FIS output / 1000 orders
moves of equal bound (it never outweighs one step: 100 * 0.9^20 * 0.1 = 1.2).
Acting greedily on upper bounds explores exactly the moves that could still
lie on a shorter path, and replaying Eq. 4 on the learned model until it is at
its fixed point after each new move carries each discovery everywhere at once
(without it, one-step updates lower a dead end's values one visit at a time,
LRTA*'s "heuristic depression": 30-60 episodes on generated boards instead of
at most 23). Once the greedy path runs over tried moves only it is the
optimal one: a path whose exact value beats the upper bound of every
alternative. It learns only from its episodes on the board; the referee is
never consulted.

Moves that are not available (off the board with off_board='mask') hold
Q = -inf, so they get probability 0 and never win a max.

`QLearner` is one learner (one seed) on one board; `run_seeds` runs many
seeds for the experiments. Each seed draws its random numbers from its own
generator, a fixed number per episode, so a seed's run is the same in the
planner node and in the experiments. The per-move loops are compiled by numba
(learning_loops.py), one implementation for every algorithm.
"""
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from nao_foql_planner import learning_loops
from nao_foql_planner.checkerboard import ACTION_CELLS, Board


@dataclass(frozen=True)
class Algorithm:
    name: str
    selection: str
    initialisation: str
    planning: str = 'none'


ALGORITHMS = {
    'traditional': Algorithm('traditional', selection='uniform', initialisation='zeros'),
    'optimized': Algorithm('optimized', selection='boltzmann', initialisation='zeros'),
    'foql': Algorithm('foql', selection='boltzmann', initialisation='fis'),
    'foql_plus': Algorithm('foql_plus', selection='greedy', initialisation='optimistic', planning='replay'),
}
PAPER_ALGORITHMS = ('traditional', 'optimized', 'foql')
SELECTIONS = {'uniform': learning_loops.UNIFORM, 'boltzmann': learning_loops.BOLTZMANN,
              'greedy': learning_loops.GREEDY}
INITIALISATIONS = ('zeros', 'fis', 'optimistic')
PLANNINGS = ('none', 'replay')
FIS_TIE_BREAK = 1e-3
"""Weight of the FIS output in foql_plus's Q0: it only orders moves of equal optimistic bound."""
REPLAY_TOLERANCE = 1e-9
REPLAY_MAX_SWEEPS = 500
"""A replay stops at the learned model's fixed point (no Q changes by more than the tolerance); the cap is
far above the sweeps measured (compare_learners' replay_sweeps_max)."""
OUTCOMES = {learning_loops.TARGET: 'target', learning_loops.COLLISION: 'collision', learning_loops.LOOP: 'loop'}


def get_algorithm(algorithm: str | Algorithm) -> Algorithm:
    """The Algorithm for a name of ALGORITHMS (or a custom Algorithm, checked)."""
    if isinstance(algorithm, Algorithm):
        if (algorithm.selection not in SELECTIONS or algorithm.initialisation not in INITIALISATIONS
                or algorithm.planning not in PLANNINGS):
            raise ValueError(f'algorithm must combine a selection of {tuple(SELECTIONS)}, an initialisation of '
                             f'{INITIALISATIONS} and a planning of {PLANNINGS}, got {algorithm!r}')
        return algorithm
    if algorithm not in ALGORITHMS:
        raise ValueError(f'algorithm must be one of {sorted(ALGORITHMS)}, got {algorithm!r}')
    return ALGORITHMS[algorithm]


def action_probabilities(q: np.ndarray, selection: str, k: float) -> np.ndarray:
    """P(a|s) (..., 4) of a selection rule ('uniform', 'boltzmann' with base k, 'greedy') for Q values (..., 4).

    Eq. 5 is a softmax with temperature 1/ln k: k^Q_i / sum_j k^Q_j = exp(ln k (Q_i - max Q)) / sum_j (...),
    so subtracting the maximum keeps it finite for any Q (k = 2 and Q = 1e4 would overflow k^Q).
    """
    if selection not in SELECTIONS:
        raise ValueError(f'selection must be one of {tuple(SELECTIONS)}, got {selection!r}')
    rows = np.asarray(q, dtype=float).reshape(-1, 4)
    top = rows.max(axis=1, keepdims=True)
    if selection == 'uniform':
        weights = (rows != -np.inf).astype(float)
    elif selection == 'boltzmann':
        weights = np.exp((rows - top) * math.log(k))
    else:
        weights = (rows == top).astype(float)
    return (weights / weights.sum(axis=1, keepdims=True)).reshape(np.shape(q))


def initial_q(board: Board, initialisation: str) -> np.ndarray:
    """Q0 (n_states, 4): zeros; Eq. 7 (danger_q in the danger area, the FIS output in the safe area); or
    foql_plus's optimistic bound (module docstring)."""
    config = board.config
    if initialisation == 'zeros':
        q = np.zeros((board.n_states, 4))
    else:
        coords = board.board_coords()
        target = board.board_coords([board.target])[0]
        moved = coords[:, None, :] + ACTION_CELLS[None] * board.cell_size
        progress = np.linalg.norm(coords - target, axis=1)[:, None] - np.linalg.norm(moved - target, axis=2)
        q = config.fis.evaluate(board.clearance[:, None], progress)
        if initialisation == 'optimistic':
            cells = np.rint(np.abs(moved - target).sum(axis=2) / board.cell_size)
            q = config.target_reward * config.gamma ** cells + FIS_TIE_BREAK * q
            q[board.collides] = config.danger_q
        elif config.fis_danger_reading == 'state':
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


def greedy_path(q: np.ndarray, board: Board) -> GreedyPath:
    """Follow argmax Q from the start until the target ('target'), the danger area ('collision') or a repeat ('loop')."""
    states, outcome = learning_loops.follow(np.ascontiguousarray(q, dtype=float), board.next_state, board.collides,
                                            board.reaches, board.start)
    return GreedyPath(tuple(states.tolist()), OUTCOMES[outcome])


class QLearner:
    """One Q-learner (one seed) on one board, advanced one episode at a time."""

    def __init__(self, board: Board, algorithm: str | Algorithm, seed: int):
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f'seed must be an integer >= 0, got {seed!r}')
        self.board = board
        self.algorithm = get_algorithm(algorithm)
        self.seed = int(seed)
        self.episodes_run = 0
        self.replay_sweeps = []  # per episode, with planning 'replay': the most sweeps one replay took
        self._generator = np.random.default_rng(self.seed)
        self._q = np.ascontiguousarray(initial_q(board, self.algorithm.initialisation))
        self._tried = np.zeros((board.n_states, 4), dtype=bool)
        self._order = np.zeros(board.n_states * 4, dtype=np.int64)
        self._n_tried = 0

    @property
    def q(self) -> np.ndarray:
        """A copy of the Q table (n_states, 4)."""
        return self._q.copy()

    @property
    def tried(self) -> np.ndarray:
        """(n_states, 4) the moves made at least once: the learned model."""
        return self._tried.copy()

    def run_episode(self) -> int:
        """One episode from the start, Eq. 4 after every move (and the replay after every new one, if any);
        returns the moves made (tentative steps)."""
        board, config = self.board, self.board.config
        draws = 1.0 - self._generator.random(config.max_steps_per_episode)
        steps, self._n_tried, sweeps = learning_loops.run_episode(
            self._q, board.next_state, board.reward, board.terminal, draws, board.start,
            SELECTIONS[self.algorithm.selection], math.log(config.k), config.gamma, self._tried, self._order,
            self._n_tried, self.algorithm.planning == 'replay', REPLAY_TOLERANCE, REPLAY_MAX_SWEEPS)
        if self.algorithm.planning == 'replay':
            self.replay_sweeps.append(int(sweeps))
        self.episodes_run += 1
        return int(steps)

    def greedy_path(self) -> GreedyPath:
        """The current greedy path from the start."""
        return greedy_path(self._q, self.board)


@dataclass(frozen=True)
class SeedRuns:
    """Learning histories of many seeds; column e is after the (e+1)-th episode. replay_sweeps (S, E): with
    planning 'replay', the most sweeps one replay took in each episode (0 without)."""
    algorithm: str
    seeds: tuple[int, ...]
    steps_per_episode: np.ndarray
    path_steps: np.ndarray
    paths_at: dict
    replay_sweeps: np.ndarray | None = None

    @property
    def reached(self) -> np.ndarray:
        """(S, E) whether the greedy path after each episode reaches the target without entering the danger area."""
        return self.path_steps >= 0


def run_seeds(board: Board, algorithm: str | Algorithm, seeds: Sequence[int], episodes: int,
              keep_paths_at: Sequence[int] = (), progress: Callable[[int], None] | None = None,
              jobs: int = 1) -> SeedRuns:
    """Learn for `episodes` episodes with every seed; record the steps of each episode and the greedy path after it.

    path_steps[s, e] is the number of steps of seed s's greedy path after episode e + 1, or -1 if that
    path does not reach the target safely. paths_at[N] holds every seed's GreedyPath after N episodes.
    `progress(seeds_done)` is called after each seed (after each process's share with jobs > 1). With
    jobs > 1 the seeds are shared out over that many processes; each seed runs alone as always, so the
    result is the same as with jobs = 1.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f'episodes must be an integer >= 1, got {episodes!r}')
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f'jobs must be an integer >= 1, got {jobs!r}')
    seeds = tuple(seeds)
    if not seeds:
        raise ValueError('seeds must hold at least one seed, got none')
    bad = [n for n in keep_paths_at if not 1 <= n <= episodes]
    if bad:
        raise ValueError(f'keep_paths_at must lie in [1, episodes={episodes}], got {bad!r}')
    if jobs > 1 and len(seeds) > 1:
        return _run_seeds_in_processes(board, algorithm, seeds, episodes, tuple(keep_paths_at), progress, jobs)
    steps = np.zeros((len(seeds), episodes), dtype=int)
    path_steps = np.zeros((len(seeds), episodes), dtype=int)
    sweeps = np.zeros((len(seeds), episodes), dtype=int)
    paths_at = {n: [] for n in keep_paths_at}
    for row, seed in enumerate(seeds):
        learner = QLearner(board, algorithm, seed)
        for episode in range(episodes):
            steps[row, episode] = learner.run_episode()
            path = learner.greedy_path()
            path_steps[row, episode] = path.steps if path.reached else -1
            if episode + 1 in paths_at:
                paths_at[episode + 1].append(path)
        sweeps[row, :len(learner.replay_sweeps)] = learner.replay_sweeps
        if progress is not None:
            progress(row + 1)
    return SeedRuns(algorithm=get_algorithm(algorithm).name, seeds=seeds, steps_per_episode=steps,
                    path_steps=path_steps, paths_at=paths_at, replay_sweeps=sweeps)


def _run_seeds_in_processes(board, algorithm, seeds, episodes, keep_paths_at, progress, jobs) -> SeedRuns:
    """run_seeds with the seeds split into `jobs` consecutive shares, one process each (forked: the board
    and the compiled loops are inherited), put back together in seed order."""
    import concurrent.futures
    import multiprocessing
    shares = [tuple(int(seed) for seed in share) for share in np.array_split(np.array(seeds), min(jobs, len(seeds)))]
    context = multiprocessing.get_context('fork')
    with concurrent.futures.ProcessPoolExecutor(max_workers=len(shares), mp_context=context) as pool:
        futures = [pool.submit(run_seeds, board, algorithm, share, episodes, keep_paths_at) for share in shares]
        done = 0
        for future in concurrent.futures.as_completed(futures):
            done += len(future.result().seeds)
            if progress is not None:
                progress(done)
        parts = [future.result() for future in futures]
    return SeedRuns(algorithm=parts[0].algorithm, seeds=seeds,
                    steps_per_episode=np.vstack([part.steps_per_episode for part in parts]),
                    path_steps=np.vstack([part.path_steps for part in parts]),
                    paths_at={n: [path for part in parts for path in part.paths_at[n]] for n in keep_paths_at},
                    replay_sweeps=np.vstack([part.replay_sweeps for part in parts]))


def episodes_to_optimal(path_steps: np.ndarray, optimal_steps: int) -> list[int | None]:
    """Per row of path_steps (S, E): the first N after which the greedy path is optimal and stays so to the end, else None."""
    optimal = np.asarray(path_steps) == optimal_steps
    stays_optimal = np.flip(np.logical_and.accumulate(np.flip(optimal, axis=1), axis=1), axis=1)
    first = []
    for row in stays_optimal:
        hits = np.flatnonzero(row)
        first.append(int(hits[0]) + 1 if len(hits) else None)
    return first
