"""Moving bodies: the local map's moving returns grouped into bodies and tracked, so the monitor knows where
they will be (issue 12).

Standing is not always safe: on patrol a box sweeps through a robot that stood in its lane, and a robot
that stood between two lanes was hit by the one it had not yielded to. To choose between walking on,
standing and stepping aside the monitor predicts each body at constant velocity.

Each scan's moving returns that the scan itself hit (the body's surface now, not cells it left in its
shadow) are grouped into clusters (single linkage: returns within link_m are one body). A cluster is
matched to the track whose predicted centroid is nearest, within gate_m; one matched to none starts a new
track, and a track unseen for lost_after_s is dropped. A track's velocity is the least-squares slope of its
centroids over the last velocity_window_s; it is unknown (None) until they span min_span_s, and a body
faster than max_speed_m_s is not believed (two bodies swapped in the matching).
"""
import collections
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from nao_foql_planner.validation import require_positive


@dataclass(frozen=True)
class BodyTrackerConfig:
    link_m: float = 0.3               # returns this close are one body [m]
    gate_m: float = 0.5               # a cluster farther than this from every track's prediction is a new body [m]
    lost_after_s: float = 0.5         # a track unseen this long is dropped [s]
    velocity_window_s: float = 1.0    # the velocity fits the centroids of this last stretch [s]
    min_span_s: float = 0.3           # ... once they span this long [s]
    max_speed_m_s: float = 2.0        # a faster fit is not believed [m/s]

    def __post_init__(self):
        require_positive(self, ('link_m', 'gate_m', 'lost_after_s', 'velocity_window_s', 'min_span_s',
                                'max_speed_m_s'))
        if self.min_span_s > self.velocity_window_s:
            raise ValueError(f'min_span_s ({self.min_span_s}) must not exceed velocity_window_s '
                             f'({self.velocity_window_s})')


@dataclass
class Body:
    track_id: int
    points: np.ndarray                 # (N, 2) its returns in the latest scan that saw it (map frame)
    velocity: np.ndarray | None        # (2,) [m/s], None until known
    last_seen: float
    history: collections.deque = field(default_factory=collections.deque)   # (t, centroid x, centroid y)

    @property
    def centroid(self) -> np.ndarray:
        return np.array(self.history[-1][1:])

    def returns_at(self, times):
        """Its returns carried along at its velocity (without one: where they were seen) to times [s]: (N, 2)
        for one time, (T, N, 2) for T of them."""
        velocity = self.velocity if self.velocity is not None else np.zeros(2)
        after = np.asarray(times, dtype=float) - self.last_seen
        return self.points + after[..., None, None] * velocity


def clusters(points, link_m):
    """Index arrays, one per group of points linked by chains of distances <= link_m."""
    if not len(points):
        return []
    pairs = cKDTree(points).query_pairs(link_m, output_type='ndarray')
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points), len(points)))
    count, labels = connected_components(graph, directed=False)
    return [np.flatnonzero(labels == label) for label in range(count)]


class BodyTracker:
    """Feed it each scan's moving returns (update); read `bodies`."""

    def __init__(self, config=BodyTrackerConfig()):
        self.config = config
        self.bodies: list[Body] = []
        self._next_id = 0

    def reset(self):
        self.bodies = []

    def update(self, points, t):
        """The moving returns hit by the scan taken at t (N, 2); scans arrive in time order."""
        config = self.config
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        self.bodies = [body for body in self.bodies if t - body.last_seen < config.lost_after_s]
        groups = clusters(points, config.link_m)
        centroids = np.array([points[group].mean(axis=0) for group in groups]).reshape(-1, 2)
        predicted = np.array([body.centroid + (body.velocity if body.velocity is not None else 0.0)
                              * (t - body.last_seen) for body in self.bodies]).reshape(-1, 2)
        distances = np.hypot(*(centroids[:, None, :] - predicted[None, :, :]).transpose(2, 0, 1))
        matched_cluster, matched_body = set(), set()
        for flat in np.argsort(distances, axis=None):   # nearest pairs first: a greedy assignment
            c, b = np.unravel_index(flat, distances.shape)
            if distances[c, b] > config.gate_m:
                break
            if c in matched_cluster or b in matched_body:
                continue
            matched_cluster.add(c)
            matched_body.add(b)
            self._observe(self.bodies[b], points[groups[c]], centroids[c], t)
        for c, group in enumerate(groups):
            if c not in matched_cluster:
                body = Body(self._next_id, points[group], None, t)
                self._next_id += 1
                self._observe(body, points[group], centroids[c], t)
                self.bodies.append(body)

    def _observe(self, body, points, centroid, t):
        config = self.config
        body.points, body.last_seen = points, t
        body.history.append((t, float(centroid[0]), float(centroid[1])))
        while body.history[0][0] < t - config.velocity_window_s:
            body.history.popleft()
        samples = np.array(body.history)
        body.velocity = None
        if samples[-1, 0] - samples[0, 0] >= config.min_span_s:
            times = samples[:, 0] - samples[:, 0].mean()
            velocity = times @ (samples[:, 1:] - samples[:, 1:].mean(axis=0)) / (times @ times)
            if np.hypot(*velocity) <= config.max_speed_m_s:
                body.velocity = velocity


def predicted_clearance(bodies, robot_positions, times, now):
    """The smallest distance from the robot, at robot_positions (T, 2) at times (T,) after now [s], to any
    body's returns carried along at its velocity from when they were seen (a body with none yet: where it
    is); inf without bodies."""
    clearance = math.inf
    times = now + np.asarray(times, dtype=float)
    for body in bodies:
        gaps = np.hypot(*(body.returns_at(times) - robot_positions[:, None, :]).transpose(2, 0, 1))
        clearance = min(clearance, float(gaps.min()))
    return clearance
