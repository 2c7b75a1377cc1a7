"""Smoothing the checkerboard path into a few long segments with rounded corners that keep the safe distance.

The learners hand over a staircase: one waypoint per 0.1 m cell, right-angle
turns, 23 steps on the paper scenario where the straight-line shortcuts are
shorter and need no stop to turn. The smoothed path is built in two passes, both
checked against the very obstacle points the board was built from:

1. Shortcuts. Among all polylines through a subsequence of the raw waypoints
   (first and last kept), the shortest whose every new segment keeps a
   clearance greater than the safe distance (strictly, as the board's safe
   states do) to every obstacle point: a shortest path over the "visible"
   pairs (i, j), found by dynamic programming in index order. A raw step
   (i, i + 1) is always allowed, so a solution always exists and the smoothed
   path is never closer to an obstacle point than the smaller of the safe
   distance and the raw polyline's own clearance (a step between two safe cell
   centres can dip up to s - sqrt(s^2 - c^2 / 4), 3.6 mm at s = 0.35 m,
   c = 0.1 m, inside it).
2. Rounded corners. Each interior corner becomes a circular arc tangent to
   both segments, of the largest radius up to `corner_radius_m` that fits in
   half of each segment and whose sampled arc keeps the same clearance (the
   arc lies inside the corner, where the obstacle usually is); the radius is
   halved until it fits or drops below MIN_RADIUS_M, and the corner stays
   sharp. A NAO turning at 0.5 rad/s at 0.16 m/s follows a 0.32 m radius
   without slowing.

`polyline_distances` is the one point-to-path distance of this package: the
obstacle monitor measures the followed path's clearance with it too, so a
long smoothed segment is checked along its length, not at its two ends.
"""
import math
from dataclasses import dataclass

import numpy as np

MIN_RADIUS_M = 0.02
ARC_SPACING_M = 0.05
"""Arc sampling: the chord of a 0.05 m step on a 0.3 m radius lies 1 mm inside the arc."""
CLEARANCE_TOLERANCE_M = 1e-9


def segment_distances(points, starts, ends) -> np.ndarray:
    """(M, S) distance from each of M points to each of S segments starts[k] -> ends[k]."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    ends = np.asarray(ends, dtype=float).reshape(-1, 2)
    direction = ends - starts
    length_sq = np.einsum('ij,ij->i', direction, direction)
    offset = points[:, None, :] - starts[None, :, :]
    with np.errstate(invalid='ignore', divide='ignore'):
        along = np.where(length_sq > 0.0, np.einsum('msj,sj->ms', offset, direction) / length_sq, 0.0)
    along = np.clip(along, 0.0, 1.0)
    nearest = starts[None, :, :] + along[..., None] * direction[None, :, :]
    return np.hypot(points[:, None, 0] - nearest[..., 0], points[:, None, 1] - nearest[..., 1])


def polyline_distances(points, path) -> np.ndarray:
    """(M,) distance from each point to the polyline `path` (K, 2); a single waypoint is a point."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(path) == 0:
        return np.full(len(points), np.inf)
    if len(path) == 1 or len(points) == 0:
        return np.hypot(*(points - path[0]).T) if len(points) else np.zeros(0)
    return segment_distances(points, path[:-1], path[1:]).min(axis=1)


def rest_of_path(path, xy) -> np.ndarray:
    """The part of the polyline from the foot of `xy` on its nearest segment to the end."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    if len(path) < 2:
        return path.copy()
    xy = np.asarray(xy, dtype=float).reshape(1, 2)
    k = int(np.argmin(segment_distances(xy, path[:-1], path[1:])[0]))
    direction = path[k + 1] - path[k]
    along = float(np.clip((xy[0] - path[k]) @ direction / (direction @ direction), 0.0, 1.0))
    return np.vstack([path[k] + along * direction, path[k + 1:]])


def path_clearance(path, points) -> float:
    """The smallest distance from the polyline to any obstacle point (inf without points)."""
    distances = polyline_distances(points, path)
    return float(distances.min()) if distances.size else math.inf


def path_length(path) -> float:
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    return float(np.hypot(*np.diff(path, axis=0).T).sum()) if len(path) > 1 else 0.0


def shortcut(path, points, safe_distance: float) -> np.ndarray:
    """The shortest polyline through a subsequence of `path`'s waypoints whose new segments keep more than
    safe_distance from every point (pass 1 of the module docstring)."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    count = len(path)
    if count <= 2:
        return path.copy()
    best = np.full(count, np.inf)
    previous = np.zeros(count, dtype=int)
    best[0] = 0.0
    for i in range(count - 1):
        ends = path[i + 1:]
        lengths = np.hypot(*(ends - path[i]).T)
        if len(points):
            visible = segment_distances(points, np.repeat(path[i:i + 1], len(ends), axis=0), ends).min(axis=0) \
                > safe_distance + CLEARANCE_TOLERANCE_M
        else:
            visible = np.ones(len(ends), dtype=bool)
        visible[0] = True  # the raw step itself
        candidates = np.where(visible, best[i] + lengths, np.inf)
        better = candidates < best[i + 1:] - 1e-12
        best[i + 1:][better] = candidates[better]
        previous[i + 1:][better] = i
    order = [count - 1]
    while order[-1] != 0:
        order.append(previous[order[-1]])
    return path[order[::-1]]


def _arc(before, corner, after, radius):
    """Points of the arc of `radius` tangent to before->corner and corner->after, or None if it does not fit."""
    incoming = corner - before
    outgoing = after - corner
    length_in, length_out = np.hypot(*incoming), np.hypot(*outgoing)
    incoming, outgoing = incoming / length_in, outgoing / length_out
    turn = math.atan2(incoming[0] * outgoing[1] - incoming[1] * outgoing[0], float(incoming @ outgoing))
    if abs(turn) < 1e-6 or abs(turn) > math.pi - 1e-6:
        return None  # straight on, or a U-turn (no tangent circle)
    tangent_length = radius * math.tan(abs(turn) / 2.0)
    if tangent_length > min(length_in, length_out) / 2.0:
        return None
    entry = corner - incoming * tangent_length
    left = np.array([-incoming[1], incoming[0]]) * math.copysign(1.0, turn)
    centre = entry + left * radius
    start_angle = math.atan2(*(entry - centre)[::-1])
    samples = max(2, math.ceil(radius * abs(turn) / ARC_SPACING_M) + 1)
    angles = start_angle + np.linspace(0.0, turn, samples)
    return centre + radius * np.column_stack([np.cos(angles), np.sin(angles)])


def round_corners(path, points, safe_distance: float, corner_radius_m: float) -> tuple[np.ndarray, int]:
    """`path` with each interior corner replaced by the widest arc that keeps the clearance (pass 2), and
    the number of corners rounded."""
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(path) <= 2 or corner_radius_m < MIN_RADIUS_M:
        return path.copy(), 0
    pieces, rounded = [path[:1]], 0
    for k in range(1, len(path) - 1):
        radius, arc = corner_radius_m, None
        while radius >= MIN_RADIUS_M:
            arc = _arc(path[k - 1], path[k], path[k + 1], radius)
            if arc is not None and (not len(points) or path_clearance(arc, points) > safe_distance
                                    + CLEARANCE_TOLERANCE_M):
                break
            arc, radius = None, radius / 2.0
        pieces.append(path[k:k + 1] if arc is None else arc)
        rounded += arc is not None
    pieces.append(path[-1:])
    return np.vstack(pieces), rounded


@dataclass(frozen=True)
class SmoothedPath:
    """The raw path, what the robot follows, and how they compare."""
    raw: np.ndarray
    path: np.ndarray
    raw_length_m: float
    length_m: float
    clearance_m: float       # of the smoothed path to the obstacle points (inf without points)
    corners: int             # interior vertices after shortcutting
    rounded: int             # of which became arcs


def smooth_path(path, points, safe_distance: float, corner_radius_m: float = 0.3) -> SmoothedPath:
    """Shortcuts, then rounded corners (module docstring); both keep the clearance the raw path had."""
    raw = np.asarray(path, dtype=float).reshape(-1, 2)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if not (math.isfinite(safe_distance) and safe_distance > 0.0):
        raise ValueError(f'safe_distance must be a finite number > 0 m, got {safe_distance!r}')
    if not (math.isfinite(corner_radius_m) and corner_radius_m >= 0.0):
        raise ValueError(f'corner_radius_m must be a finite number >= 0 m, got {corner_radius_m!r}')
    if not np.all(np.isfinite(raw)) or not np.all(np.isfinite(points)):
        raise ValueError('path and obstacle points must be finite')
    straight = shortcut(raw, points, safe_distance)
    smooth, rounded = round_corners(straight, points, safe_distance, corner_radius_m)
    return SmoothedPath(raw=raw, path=smooth, raw_length_m=path_length(raw), length_m=path_length(smooth),
                        clearance_m=path_clearance(smooth, points), corners=max(len(straight) - 2, 0),
                        rounded=rounded)
