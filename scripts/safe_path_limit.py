"""The time-to-goal limit of a scenario: its shortest path that keeps a clearance, over the walker's top speed.

`shortest_safe_path(scenario, clearance, resolution)` searches the scenario's
world on a grid of `resolution` (1 cm by default): a cell is free when its
centre keeps at least `clearance` from every obstacle and pole surface
(Scenario.clearance, the ground truth, not what the robot saw). The grid graph
is 16-connected (the 8 neighbours and the 8 knight's moves), whose shortest
paths are at most 2.7 % longer than the true shortest path (the worst heading,
between two of the 16 directions); the Dijkstra path is then pulled tight with
line-of-sight shortcuts checked on the true clearance every resolution / 2,
which removes most of that excess. The start and the goal are connected to the
grid even when they lie closer than `clearance` to something (a scenario may
put the robot 0.3 m from an obstacle): they are joined to their nearest free
cell in a straight line.

The limit of issue 15 is length / top forward speed (0.16 m/s): how fast the
NAO could be at the goal if it walked the shortest safe path at full speed.
"""
import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from nao_foql_planner.smoothing import path_length

TOP_FORWARD_SPEED_MPS = 0.16
MOVES = [(dx, dy) for dx in (-2, -1, 0, 1, 2) for dy in (-2, -1, 0, 1, 2)
         if (dx, dy) != (0, 0) and math.gcd(abs(dx), abs(dy)) == 1]


def _visible(scenario, a, b, clearance, step):
    count = max(2, int(math.ceil(math.dist(a, b) / step)) + 1)
    samples = a + np.linspace(0.0, 1.0, count)[:, None] * (b - a)
    return bool(np.all(scenario.clearance(samples) >= clearance - 1e-9))


def pull_tight(scenario, path, clearance, step):
    """Greedy line-of-sight shortcuts: from each kept vertex, the farthest later vertex still visible."""
    kept, i = [path[0]], 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not _visible(scenario, path[i], path[j], clearance, step):
            j -= 1
        kept.append(path[j])
        i = j
    return np.array(kept)


def shortest_safe_path(scenario, clearance: float = 0.3, resolution: float = 0.01, margin: float = 1.0):
    """(K, 2) world-frame shortest path from start to goal keeping `clearance`, or None if there is none."""
    start = np.array([scenario.start.x, scenario.start.y])
    goal = np.array(scenario.goal, dtype=float)
    extent = np.vstack([start, goal, scenario.surface_points(0.05)])
    low, high = extent.min(axis=0) - margin, extent.max(axis=0) + margin
    nx, ny = (np.ceil((high - low) / resolution).astype(int) + 1)
    xs, ys = low[0] + resolution * np.arange(nx), low[1] + resolution * np.arange(ny)
    grid = np.stack(np.meshgrid(xs, ys, indexing='ij'), axis=-1).reshape(-1, 2)
    free = (scenario.clearance(grid) >= clearance).reshape(nx, ny)
    index = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, weights = [], [], []
    for dx, dy in MOVES:
        a = free[max(0, -dx):nx - max(0, dx), max(0, -dy):ny - max(0, dy)]
        b = free[max(0, dx):nx + min(0, dx), max(0, dy):ny + min(0, dy)]
        both = a & b
        rows.append(index[max(0, -dx):nx - max(0, dx), max(0, -dy):ny - max(0, dy)][both])
        cols.append(index[max(0, dx):nx + min(0, dx), max(0, dy):ny + min(0, dy)][both])
        weights.append(np.full(int(both.sum()), resolution * math.hypot(dx, dy)))
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(nx * ny, nx * ny)).tocsr()
    free_cells = np.flatnonzero(free.reshape(-1))
    if not len(free_cells):
        return None
    ends = [free_cells[np.argmin(np.hypot(*(grid[free_cells] - point).T))] for point in (start, goal)]
    distances, predecessors = dijkstra(graph, indices=ends[0], return_predecessors=True)
    if not np.isfinite(distances[ends[1]]):
        return None
    cells = [ends[1]]
    while cells[-1] != ends[0]:
        cells.append(predecessors[cells[-1]])
    path = np.vstack([start, grid[cells[::-1]], goal])
    tight = np.vstack([start, pull_tight(scenario, path[1:-1], clearance, resolution / 2), goal])
    return tight[np.concatenate(([True], np.hypot(*np.diff(tight, axis=0).T) > 1e-12))]


def time_limit_s(scenario, clearance: float = 0.3, resolution: float = 0.01):
    """(shortest safe path length [m], its time at TOP_FORWARD_SPEED_MPS [s]); (None, None) if none exists."""
    path = shortest_safe_path(scenario, clearance, resolution)
    if path is None:
        return None, None
    length = path_length(path)
    return length, length / TOP_FORWARD_SPEED_MPS
