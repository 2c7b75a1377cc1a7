"""Benchmark of section `map` for scripts/bench.py: LocalMap.update time for 667-beam scans, compile cost, memory.

The room is self-contained (no other package): a 7 m x 5 m room with poles and
boxes, scanned by an analytic 2-D ray caster with the head laser's geometry
(240 degrees, 0.36 degree increment, 5.6 m, 1 cm range noise), from a robot
walking a 20 m loop through it at 1 cm per scan (0.1 m/s at 10 Hz), so the
window re-centres every 0.5 m.
"""
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from nao_foql_planner.local_map import LocalMap, LocalMapConfig

BEAMS = 667
ANGLE_INCREMENT = math.radians(0.36)
ANGLE_MIN = -0.5 * (BEAMS - 1) * ANGLE_INCREMENT
RANGE_MIN, RANGE_MAX = 0.02, 5.6
RANGE_NOISE_M = 0.01
ROOM_CORNERS = ((-1.5, -2.5), (5.5, -2.5), (5.5, 2.5), (-1.5, 2.5))
POLES = ((0.6, -0.01, 0.05), (2.5, 1.2, 0.08), (3.8, -1.0, 0.1), (1.5, 1.8, 0.04))  # x, y, radius
BOXES = ((1.17, -0.29, 0.05, 0.09), (3.0, 0.3, 0.2, 0.15), (4.6, 1.5, 0.3, 0.3))     # x, y, half sizes
LOOP = ((-0.8, -1.8), (4.8, -1.8), (4.8, 0.9), (-0.8, 0.9))  # clear of every obstacle by >= 0.2 m


def room_segments() -> np.ndarray:
    """(K, 2, 2) wall and box edges."""
    segments = [(ROOM_CORNERS[i], ROOM_CORNERS[(i + 1) % 4]) for i in range(4)]
    for x, y, half_x, half_y in BOXES:
        corners = [(x - half_x, y - half_y), (x + half_x, y - half_y), (x + half_x, y + half_y),
                   (x - half_x, y + half_y)]
        segments += [(corners[i], corners[(i + 1) % 4]) for i in range(4)]
    return np.array(segments, dtype=float)


def room_ranges(origin, yaw, rng, segments) -> np.ndarray:
    """Ranges of one scan from origin (x, y) heading yaw: first surface of segments or POLES, +inf beyond RANGE_MAX."""
    angles = yaw + ANGLE_MIN + ANGLE_INCREMENT * np.arange(BEAMS)
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    origin = np.asarray(origin, dtype=float)
    starts, edges = segments[:, 0] - origin, segments[:, 1] - segments[:, 0]
    denominator = directions[:, None, 0] * edges[None, :, 1] - directions[:, None, 1] * edges[None, :, 0]
    with np.errstate(divide='ignore', invalid='ignore'):
        t = (starts[None, :, 0] * edges[None, :, 1] - starts[None, :, 1] * edges[None, :, 0]) / denominator
        u = (starts[None, :, 0] * directions[:, None, 1] - starts[None, :, 1] * directions[:, None, 0]) / denominator
    valid = (t >= 0) & (u >= 0) & (u <= 1)
    hits = np.where(valid, t, np.inf).min(axis=1)
    for x, y, radius in POLES:
        offset = origin - (x, y)
        half_b = directions @ offset
        discriminant = half_b ** 2 - (offset @ offset - radius ** 2)
        entry = -half_b - np.sqrt(np.maximum(discriminant, 0.0))
        hits = np.where((discriminant >= 0) & (entry >= 0), np.minimum(hits, entry), hits)
    finite = np.isfinite(hits)
    hits[finite] += RANGE_NOISE_M * rng.standard_normal(np.count_nonzero(finite))
    return np.where(hits <= RANGE_MAX, np.clip(hits, RANGE_MIN, None), np.inf)


def loop_poses(step_m=0.01):
    """Laser poses along LOOP, step_m apart, heading along the walk."""
    poses = []
    for (x0, y0), (x1, y1) in zip(LOOP, LOOP[1:] + LOOP[:1]):
        length = math.hypot(x1 - x0, y1 - y0)
        yaw = math.atan2(y1 - y0, x1 - x0)
        for s in np.arange(0.0, length, step_m):
            poses.append((x0 + s / length * (x1 - x0), y0 + s / length * (y1 - y0), yaw))
    return poses


_FIRST_UPDATE = f'''
import sys, time
import numpy as np
started = time.perf_counter()
from nao_foql_planner.local_map import LocalMap
imported = time.perf_counter()
LocalMap().update(np.full({BEAMS}, 2.0), {ANGLE_MIN!r}, {ANGLE_INCREMENT!r}, {RANGE_MIN!r}, {RANGE_MAX!r},
                  (0.0, 0.0, 0.0))
print(1e3 * (imported - started), 1e3 * (time.perf_counter() - imported))
'''


def first_update_ms(cache_dir) -> tuple[float, float]:
    """(import, first update) ms in a fresh process whose numba cache is cache_dir."""
    output = subprocess.run([sys.executable, '-c', _FIRST_UPDATE], check=True, capture_output=True, text=True,
                            env={**os.environ, 'NUMBA_CACHE_DIR': cache_dir}).stdout
    import_ms, update_ms = (float(value) for value in output.split())
    return import_ms, update_ms


def bench_local_map() -> dict:
    """Update time per 667-beam scan over a walked loop (window re-centring included), compile cost, memory."""
    with tempfile.TemporaryDirectory(prefix='nao_foql_numba_') as cache_dir:
        import_ms, compile_ms = first_update_ms(cache_dir)   # empty cache: compiles
        _, cached_ms = first_update_ms(cache_dir)            # cache written by the first process: loads
    rng = np.random.default_rng(0)
    segments = room_segments()
    poses = loop_poses()
    scans = [room_ranges(pose[:2], pose[2], rng, segments) for pose in poses]
    local_map = LocalMap(LocalMapConfig())
    local_map.update(scans[0], ANGLE_MIN, ANGLE_INCREMENT, RANGE_MIN, RANGE_MAX, poses[0])  # compile or load
    durations = []
    recentres = 0
    for pose, ranges in zip(poses, scans):
        origin = local_map.origin_xy
        started = time.perf_counter()
        local_map.update(ranges, ANGLE_MIN, ANGLE_INCREMENT, RANGE_MIN, RANGE_MAX, pose)
        durations.append(1e3 * (time.perf_counter() - started))
        recentres += local_map.origin_xy != origin
    started = time.perf_counter()
    for _ in range(20):
        local_map.occupied_points(poses[-1][:2], 1.5)
    points_ms = 1e3 * (time.perf_counter() - started) / 20
    started = time.perf_counter()
    for _ in range(20):
        local_map.occupancy_grid()
    grid_ms = 1e3 * (time.perf_counter() - started) / 20
    return {
        'map_update_ms_p50': float(np.percentile(durations, 50)),
        'map_update_ms_p99': float(np.percentile(durations, 99)),
        'map_update_ms_max': float(np.max(durations)),
        'map_scans': len(durations),
        'map_recentres': recentres,
        'map_occupied_cells': len(local_map.occupied_points()),
        'map_first_update_ms': compile_ms,
        'map_first_update_cached_ms': cached_ms,
        'map_import_ms': import_ms,
        'map_memory_bytes': local_map.memory_bytes,
        'map_occupied_points_1p5m_ms': points_ms,
        'map_occupancy_grid_ms': grid_ms,
    }
