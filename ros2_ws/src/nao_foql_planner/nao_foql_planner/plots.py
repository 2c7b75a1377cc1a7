"""PNG figures: the FIS (paper Fig. 4, 5), greedy paths on the board (Fig. 7, 8) and learning curves (Fig. 9)."""
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from nao_foql_planner.checkerboard import Board  # noqa: E402
from nao_foql_planner.fis import DISTANCE_UNIVERSE_M, PROGRESS_UNIVERSE_M, FuzzySystem  # noqa: E402
from nao_foql_planner.learner import GreedyPath, SeedRuns  # noqa: E402

COLOURS = {'traditional': 'tab:blue', 'optimized': 'tab:orange', 'foql': 'tab:green', 'foql_plus': 'tab:red',
           'astar': 'k'}


def _save(figure, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120, bbox_inches='tight')
    plt.close(figure)
    return path


def plot_memberships(fis: FuzzySystem, path: Path) -> Path:
    """Fig. 4: the membership functions of D and DR."""
    figure, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    for axis, sets, universe, label in ((axes[0], fis.distance_sets, DISTANCE_UNIVERSE_M, 'D: distance to the nearest obstacle [m]'),
                                        (axes[1], fis.progress_sets, PROGRESS_UNIVERSE_M, 'DR = d1 - d2: progress towards the target [m]')):
        x = np.linspace(universe[0], universe[1], 201)
        for name, membership in sets.items():
            axis.plot(x, membership(x), label=name)
        axis.set_xlabel(label)
        axis.set_ylabel('membership')
        axis.set_ylim(-0.05, 1.05)
        axis.legend()
    return _save(figure, path)


def plot_fis_surface(fis: FuzzySystem, path: Path) -> Path:
    """Fig. 5: the output surface Y(D, DR) of the FIS."""
    distance, progress = np.meshgrid(np.linspace(*DISTANCE_UNIVERSE_M, 41), np.linspace(*PROGRESS_UNIVERSE_M, 41))
    figure = plt.figure(figsize=(6, 4.5))
    axis = figure.add_subplot(projection='3d')
    axis.plot_surface(distance, progress, fis.evaluate(distance, progress), cmap='viridis')
    axis.set_xlabel('D [m]')
    axis.set_ylabel('DR [m]')
    axis.set_zlabel('Y (initial Q)')
    return _save(figure, path)


def plot_paths(board: Board, paths: dict[str, GreedyPath], title: str, path: Path) -> Path:
    """Fig. 7/8: greedy paths on the board, with the obstacle points, the danger area, start and target (map frame)."""
    figure, axis = plt.subplots(figsize=(7, 6))
    states = board.state_xy()
    axis.scatter(*states[~board.danger].T, s=6, c='0.75', label='safe state')
    axis.scatter(*states[board.danger].T, s=14, c='tab:red', alpha=0.35, label='danger area')
    axis.scatter(*board.obstacle_points.T, s=4, c='k', label='obstacle points')
    shift = board.cell_size * 0.08
    for index, (name, greedy) in enumerate(paths.items()):
        xy = board.state_xy(list(greedy.states)) + shift * (index - 1)
        status = f'{greedy.steps} steps' if greedy.reached else f'fails ({greedy.outcome})'
        axis.plot(*xy.T, '-o', ms=3, color=COLOURS.get(name), label=f'{name}: {status}')
    for state, marker, name in ((board.start, 's', 'start'), (board.target, '*', 'target')):
        axis.plot(*board.state_xy([state])[0], marker, ms=12, color='tab:purple' if name == 'start' else 'tab:blue',
                  label=name, linestyle='none')
    axis.set_aspect('equal')
    axis.set_xlabel('x [m] (map)')
    axis.set_ylabel('y [m] (map)')
    axis.set_title(title)
    axis.legend(fontsize=7, loc='upper left', bbox_to_anchor=(1.01, 1.0))
    return _save(figure, path)


def _quantiles(values: np.ndarray, qs: tuple[float, ...]) -> np.ndarray:
    """Per column quantiles of values (S, E) with inf for never; inf results become NaN (a gap in the plot)."""
    result = np.quantile(values, qs, axis=0, method='inverted_cdf')
    return np.where(np.isinf(result), np.nan, result)


def plot_path_steps(runs: dict[str, SeedRuns], optimal_steps: int, path: Path) -> Path:
    """Fig. 9a: greedy path steps after N episodes (median and IQR over seeds; a failing path counts as infinitely long), and the fractions of seeds whose path reaches / is optimal."""
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True, gridspec_kw={'height_ratios': [3, 2]})
    for name, run in runs.items():
        episodes = np.arange(1, run.path_steps.shape[1] + 1)
        steps = np.where(run.path_steps >= 0, run.path_steps, np.inf).astype(float)
        low, median, high = _quantiles(steps, (0.25, 0.5, 0.75))
        colour = COLOURS.get(name)
        top.plot(episodes, median, color=colour, label=f'{name} median')
        top.fill_between(episodes, low, high, color=colour, alpha=0.2)
        bottom.plot(episodes, run.reached.mean(axis=0), color=colour, label=f'{name} reaches')
        bottom.plot(episodes, (run.path_steps == optimal_steps).mean(axis=0), color=colour, linestyle='--',
                    label=f'{name} optimal')
    top.axhline(optimal_steps, color='k', linestyle=':', label=f'optimum: astar ({optimal_steps})')
    top.set_ylabel('greedy path steps')
    top.legend(fontsize=8)
    bottom.set_xlabel('episodes N')
    bottom.set_ylabel('fraction of seeds')
    bottom.set_ylim(-0.02, 1.02)
    bottom.legend(fontsize=7, ncol=3)
    return _save(figure, path)


def plot_tentative_steps(runs: dict[str, SeedRuns], path: Path) -> Path:
    """Fig. 9b: tentative steps per episode vs N (mean over seeds, IQR band)."""
    figure, axis = plt.subplots(figsize=(8, 4))
    for name, run in runs.items():
        episodes = np.arange(1, run.steps_per_episode.shape[1] + 1)
        low, high = np.quantile(run.steps_per_episode, (0.25, 0.75), axis=0)
        colour = COLOURS.get(name)
        axis.plot(episodes, run.steps_per_episode.mean(axis=0), color=colour, label=f'{name} mean')
        axis.fill_between(episodes, low, high, color=colour, alpha=0.15)
    axis.set_xlabel('episode N')
    axis.set_ylabel('tentative steps in episode N')
    axis.legend(fontsize=8)
    return _save(figure, path)


def plot_optimal_by(episodes_to_optimal: dict[str, list], episodes: int, title: str, path: Path) -> Path:
    """Fig. 9a over many boards: the fraction of runs whose greedy path is optimal and stays so by episode N."""
    figure, axis = plt.subplots(figsize=(8, 4))
    counts = np.arange(1, episodes + 1)
    for name, first in episodes_to_optimal.items():
        late = np.array([np.inf if n is None else n for n in first], dtype=float)
        axis.step(counts, (late[:, None] <= counts[None]).mean(axis=0), where='post', color=COLOURS.get(name),
                  label=name)
    axis.set_xlabel('episodes N')
    axis.set_ylabel('fraction of runs optimal by N')
    axis.set_ylim(-0.02, 1.02)
    axis.set_title(title)
    axis.legend(fontsize=8)
    return _save(figure, path)
