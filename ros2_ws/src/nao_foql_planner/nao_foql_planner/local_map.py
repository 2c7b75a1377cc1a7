"""The local obstacle map: a rolling log-odds grid, marked by laser returns and cleared by raytracing.

One owner integrates every scan; the monitor triggers and validates the path
against it and the planner builds its board from what it holds, far sides seen
later included. Its memory is fixed by the configuration (a square window that
follows the robot), so neither its size nor the cost of a scan grows with the
mission, and an obstacle that was misseen or has moved away is cleared, as in
Nav2's obstacle layer.

Grid. Cells of resolution_m (0.025 m: the planner plans at a 0.35 m safe
distance and the mission must keep 0.28 m: quantisation must stay at 1-2 cm)
in a window of size_m (10 m, 400 x 400 cells, 6.08 MB). A cell is addressed by
its map-frame index (floor(x / resolution), floor(y / resolution)), so a point
on a boundary belongs to the cell above it, and it keeps that index for ever:
when the laser is farther than recentre_distance_m (0.5 m) from the window's
centre, the window moves by whole cells to centre it again; cells that leave
are forgotten, those that enter are unknown, and nothing else changes (the
storage is a ring: moving costs rows and columns, not the grid). The
configuration guarantees that every beam within the marking and clearing
ranges (4 m) stays inside the window. Each cell holds a log-odds l (0 unknown),
the exact map position of its latest return (so the points handed out have no
quantisation error), and the "reported" flag of the monitor's hysteresis.

One scan (`update`; REP 117 ranges):
- A return is a reading with range_min <= r <= range_max and r > 0. From
  mark_min_range_m to mark_max_range_m it marks its cell: l = min(max(l, 0)
  + hit, l_max), and the cell remembers the return. A return nearer than
  mark_min_range_m (0.15 m, the robot's footprint; Nav2's obstacle_min_range)
  is the robot's own body or something overlapping it, which no plan avoids:
  marked, it was a cell at the robot's own place that no beam had seen free
  first, so never moving (the simulator's bodies walk through a standing
  robot and give range_min returns), and the goal checks took it for the
  room. Its beam still clears up to it; the safety stop reads the scan
  itself. A return counts in full even in a cell seen free before (the
  max(l, 0)): an obstacle that walks into free space is an obstacle at once.
- A beam's free part runs from the laser to min(r, range_max,
  clear_max_range_m): +inf and readings beyond range_max ("no return within
  range") are free up to range_max. NaN, -inf, 0 and readings below range_min
  are unknown: they mark and clear nothing.
- A cell that holds no return (l <= 0) is lowered, l = max(l - miss, l_min),
  by the beams whose free part enters it: an exact grid traversal
  (Amanatides-Woo) of each beam up to, not into, the cell holding its end point.
- A cell that holds a return p (l > 0) is lowered only if the two beams on
  either side of p's bearing both have free parts reaching beyond p (strictly):
  p then lies inside the free space this scan has seen. A beam that merely
  crosses the free corner of the cell (a grazing beam past a silhouette, or
  along a face seen edge-on) says nothing about the obstacle part of the cell.
- A cell holding a return within guard_cells (2, Chebyshev) of a return of the
  same scan is not lowered by it: with 1 cm range noise a surface's returns
  spread over two cells, and the nearer ones must not be cleared by the beams
  that reach the farther ones. So obstacles may be up to 2 cells (5 cm) thick
  toward the robot, which the 0.35 m safe distance absorbs.
- A cell is raised at most once and lowered at most once per scan, whatever
  the number of beams through it, so the number of scans below does not depend
  on the range.

Log-odds (hit 2.5, miss 1.0, clamp [-2, 3.5], occupied >= 0.5, free <= -0.5):
one return makes a cell occupied (2.5); seen again it sits at the clamp, 3.5.
A cell whose obstacle has left is cleared (below 0.5) by the third scan that
shows it free if it was seen once, the fourth if seen more often (0.4 s at
10 Hz); a free cell is free after one scan. The grazing rules were measured
by walking a laser (667 beams, 1 cm noise) past the shipped scenarios' objects
at 1 cm per scan along 6 lines each, 2 seeds, and by standing for 60 scans at
53 poses next to the paper's cylinder and box, counting the true surface
cells (cells holding a point of an object's outline) that were ever occupied
and later not (tests/monitor/test_local_map.py does the paper part):

    rule for a cell holding a return             walks eroding  standing eroding
                                                 (max cells)    (max cells)
    every beam entering it lowers it (but a hit)   36/36 (21)     51/53 (51)
      the same, guard_cells 2                      12/36 (6)      24/53 (25)
    only the beam pointing at it, guard 2           1/36 (1)      18/53 (6)
    the beams on both sides of it, guard 0         32/36 (3)      36/53 (7)
      the same, guard 1                             5/36 (1)       5/53 (1)
      the same, guard 2 (the defaults)              0/36           0/53

With the defaults no occupied cell's return lay farther than 5 cm from a surface.

Moved in. A return that lands in a cell the map had seen free (l <=
free_log_odds), with the space 1.5 cells behind it along the beam seen free
before the body came (free still, or occupied by something that moved into
it: behind the face of a box sliding along it lie the box's own cells, which
its leading side hit, and behind the front of a body walking at the laser
slower than 1.5 cells a scan lies its front of the scan before), records the
scan's index in that cell: something moved
into seen free space. A static surface is first seen in unknown cells (nothing
saw through it), so `moved_in_points` tells a moving obstacle's returns from
the room's; something that stops leaves that set within the scans asked for.
So do the cells a body leaves in its own shadow: unseen, they stay occupied
and count as the room until seen again.

Queries: `occupied_points` (the returns of the occupied cells, optionally
within a radius), `moved_in_points`, `distance_to_occupied` (a k-d tree of them, rebuilt once
after each change), `occupancy_grid` (nav_msgs/OccupancyGrid data),
`mark_reported` / `is_reported` / `clear_reported` (an occupied cell that
stops being occupied loses its flag), `reset`; and of the latest scan,
`latest_usable_fraction` (its beams a return or free: under half, the
monitor calls the laser blind) and `latest_footprint_ranges` (its returns
nearer than mark_min_range_m, which the map does not keep).

Cost (scripts/bench.py section `map`, 2 shared cores): a 667-beam scan in a
room, walked at 1 cm per scan so that the window re-centres 31 times in 1660
scans, took 0.65-1.18 ms median and 0.96-1.94 ms p99 over three runs (the
larger with other work on the cores); the traversal is about 0.5 ms of it, the pass over the remembered returns under 0.05 ms. The cost
depends on the beams and the clearing range, never on the mission's length.
The scan loop is compiled by numba and cached next to this file
(__pycache__, or NUMBA_CACHE_DIR): the first update after an install or an
edit of this file compiles it, 1.2-2.0 s (plus 0.4-0.7 s to import numba and
scipy); later starts load it in 0.2-0.25 s (numba's own first-call cost). Two
processes compiling into an empty cache at once (the monitor and the planner
on a fresh install) both work and leave a cache a third one loads (tested).

For the nodes (nothing here imports rclpy):
- the owner calls update(scan.ranges, scan.angle_min, scan.angle_increment,
  scan.range_min, scan.range_max, laser_pose) for each scan, laser_pose being
  the robot's map pose composed with the base_link -> laser offset; a
  ValueError names the unusable field (log it, skip the scan);
- /foql/local_map (nav_msgs/OccupancyGrid, frame map, reliable + transient
  local, depth 1): info.resolution = resolution_m, info.height, info.width =
  shape, info.origin.position = origin_xy (orientation identity), data =
  occupancy_grid() (160 kB: a few Hz is plenty);
- the monitor's hysteresis: is_reported(scan points, same_obstacle_radius) for
  "known", and on an alert mark_reported(robot_xy, perception_radius) with
  occupied_points(robot_xy, perception_radius) as the alert's points; path
  validation: distance_to_occupied(path points, densified to about a cell)
  against path_clearance.
"""
import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.spatial import cKDTree


NEVER = -(2 ** 31)   # `_arrived` (int32 scan index) of a cell nothing moved into


@dataclass(frozen=True)
class LocalMapConfig:
    """Grid geometry, ranges and the log-odds model; the module docstring says why these values.

    resolution_m          cell side [m]
    size_m                side of the square window [m] (a whole number of cells)
    recentre_distance_m   the window is re-centred when the laser is farther than this from its centre [m]
    mark_min_range_m      returns nearer than this mark nothing: inside the robot's footprint [m]
    mark_max_range_m      returns up to this range mark their cell [m]
    clear_max_range_m     beams clear up to this range [m]
    hit_log_odds          added by a return (to max(l, 0))
    miss_log_odds         subtracted by a scan that shows the cell free
    min_log_odds, max_log_odds   the clamp
    occupied_log_odds     l >= this: occupied
    free_log_odds         l <= this: free (between the two: unknown)
    guard_cells           cells holding a return within this many cells of a return of the same scan are not lowered
    """
    resolution_m: float = 0.025
    size_m: float = 10.0
    recentre_distance_m: float = 0.5
    mark_min_range_m: float = 0.15
    mark_max_range_m: float = 4.0
    clear_max_range_m: float = 4.0
    hit_log_odds: float = 2.5
    miss_log_odds: float = 1.0
    min_log_odds: float = -2.0
    max_log_odds: float = 3.5
    occupied_log_odds: float = 0.5
    free_log_odds: float = -0.5
    guard_cells: int = 2

    def __post_init__(self):
        for name in ('resolution_m', 'size_m', 'recentre_distance_m', 'mark_min_range_m', 'mark_max_range_m',
                     'clear_max_range_m', 'hit_log_odds', 'miss_log_odds', 'min_log_odds', 'max_log_odds',
                     'occupied_log_odds', 'free_log_odds'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f'{name} must be a finite number, got {value!r}')
        for name in ('resolution_m', 'size_m', 'recentre_distance_m', 'mark_max_range_m', 'clear_max_range_m',
                     'hit_log_odds', 'miss_log_odds'):
            if getattr(self, name) <= 0:
                raise ValueError(f'{name} must be > 0, got {getattr(self, name)!r}')
        if not 0.0 <= self.mark_min_range_m < self.mark_max_range_m:
            raise ValueError(f'need 0 <= mark_min_range_m < mark_max_range_m, got {self.mark_min_range_m!r}, '
                             f'{self.mark_max_range_m!r}')
        cells = self.size_m / self.resolution_m
        if abs(cells - round(cells)) > 1e-6 * cells or round(cells) < 2:
            raise ValueError(f'size_m ({self.size_m}) must be a whole number (>= 2) of resolution_m '
                             f'({self.resolution_m}) cells')
        if not self.min_log_odds <= self.free_log_odds < 0.0 < self.occupied_log_odds <= self.max_log_odds:
            raise ValueError('log-odds limits must satisfy min_log_odds <= free_log_odds < 0 < occupied_log_odds '
                             f'<= max_log_odds (0 is unknown), got {self.min_log_odds}, {self.free_log_odds}, '
                             f'{self.occupied_log_odds}, {self.max_log_odds}')
        if self.hit_log_odds < self.occupied_log_odds:
            raise ValueError(f'hit_log_odds ({self.hit_log_odds}) must make a cell occupied '
                             f'({self.occupied_log_odds}) with one return')
        if self.recentre_distance_m < 2 * self.resolution_m:
            raise ValueError(f'recentre_distance_m ({self.recentre_distance_m}) must be >= 2 cells '
                             f'({2 * self.resolution_m} m): a re-centred laser lies up to 1.5 cells off the centre')
        reach = self.recentre_distance_m + max(self.mark_max_range_m, self.clear_max_range_m) + self.resolution_m
        if reach > self.size_m / 2:
            raise ValueError(f'size_m ({self.size_m}) must be >= 2 x (recentre_distance_m + the larger of '
                             f'mark/clear_max_range_m + one cell) = {2 * reach} so that every beam stays inside '
                             'the window')
        if isinstance(self.guard_cells, bool) or not isinstance(self.guard_cells, int) or self.guard_cells < 0:
            raise ValueError(f'guard_cells must be an integer >= 0, got {self.guard_cells!r}')

    @property
    def cells(self) -> int:
        """Cells along each side of the window."""
        return round(self.size_m / self.resolution_m)


@njit(cache=True)
def _wrap(index, cells):
    """index % cells for index in -1 .. cells (no division: the traversal's inner loop)."""
    if index < 0:
        return cells - 1
    if index >= cells:
        return 0
    return index


@njit(cache=True)
def _integrate_scan(ranges, angle_min, angle_increment, range_min, range_max, laser_x, laser_y, laser_yaw,
                    origin_col, origin_row, resolution, mark_min_range, mark_max_range, clear_max_range, guard_cells,
                    hit_log_odds, miss_log_odds, min_log_odds, max_log_odds, occupied_log_odds, free_log_odds,
                    scan_stamp, scan_index, log_odds, hit_x, hit_y, reported, stamp, arrived, since, unseen):
    """Mark the returns, then lower the cells the scan shows free (angle_increment > 0; rules in the module doc).

    Cells are addressed by their global indices (floor(x / resolution), floor(y / resolution)); the
    window holds global columns origin_col .. origin_col + cells - 1 (rows alike), stored at index
    global % cells. stamp holds scan_stamp + 2 for the cells this scan hit, + 1 for those it lowered,
    + 0 for those it guards, anything smaller for the rest. arrived holds scan_index for the cells whose
    return lands where the map had seen free space (something moved in), since for the cells a return makes
    occupied from not occupied (l <= 0), unseen for whether such a cell had never been observed (l == 0: the
    log-odds steps never sum to 0 again).
    """
    cells = log_odds.shape[0]
    beams = ranges.shape[0]
    guarded, lowered, hit = scan_stamp, scan_stamp + 1, scan_stamp + 2
    for beam in range(beams):
        r = ranges[beam]
        if not (r >= range_min and r > 0.0 and r <= range_max and mark_min_range <= r <= mark_max_range):
            continue  # NaN fails every comparison
        angle = laser_yaw + angle_min + beam * angle_increment
        x = laser_x + r * math.cos(angle)
        y = laser_y + r * math.sin(angle)
        col = int(math.floor(x / resolution))
        row = int(math.floor(y / resolution))
        if not (origin_col <= col < origin_col + cells and origin_row <= row < origin_row + cells):
            continue
        stored_row, stored_col = row % cells, col % cells
        if stamp[stored_row, stored_col] != hit:
            if log_odds[stored_row, stored_col] <= 0.0:
                since[stored_row, stored_col] = scan_index
                unseen[stored_row, stored_col] = log_odds[stored_row, stored_col] == 0.0
            if log_odds[stored_row, stored_col] <= free_log_odds:
                # Seen free, and so was the space 1.5 cells behind the return before the body came: it is
                # seen free still, or it is occupied by something that moved into it (its occupancy began
                # with an arrival; behind a box's face that slides along it lie the box's own cells, hit by
                # its leading side). A static surface hides its inside, which was never seen (unknown).
                behind_col = int(math.floor((x + 1.5 * resolution * math.cos(angle)) / resolution))
                behind_row = int(math.floor((y + 1.5 * resolution * math.sin(angle)) / resolution))
                if origin_col <= behind_col < origin_col + cells and origin_row <= behind_row < origin_row + cells:
                    behind = behind_row % cells, behind_col % cells
                    if (log_odds[behind] <= free_log_odds
                            or (log_odds[behind] >= occupied_log_odds and arrived[behind] == since[behind])):
                        arrived[stored_row, stored_col] = scan_index
            log_odds[stored_row, stored_col] = min(max(log_odds[stored_row, stored_col], 0.0) + hit_log_odds,
                                                   max_log_odds)
            stamp[stored_row, stored_col] = hit
        hit_x[stored_row, stored_col] = x
        hit_y[stored_row, stored_col] = y
        for guarded_row in range(max(row - guard_cells, origin_row), min(row + guard_cells + 1, origin_row + cells)):
            for guarded_col in range(max(col - guard_cells, origin_col),
                                     min(col + guard_cells + 1, origin_col + cells)):
                if stamp[guarded_row % cells, guarded_col % cells] < guarded:
                    stamp[guarded_row % cells, guarded_col % cells] = guarded
    free_lengths = np.empty(beams)
    for beam in range(beams):
        r = ranges[beam]
        # NaN, -inf, 0 and below range_min: unknown, no free part. +inf or beyond range_max: free up to range_max.
        free_lengths[beam] = min(r, range_max, clear_max_range) if (r >= range_min and r > 0.0) else 0.0
    laser_col = int(math.floor(laser_x / resolution))
    laser_row = int(math.floor(laser_y / resolution))
    for beam in range(beams):
        length = free_lengths[beam]
        if length <= 0.0:
            continue
        angle = laser_yaw + angle_min + beam * angle_increment
        dx = math.cos(angle)
        dy = math.sin(angle)
        if dx > 0.0:
            step_col, next_col, delta_col = 1, ((laser_col + 1) * resolution - laser_x) / dx, resolution / dx
        elif dx < 0.0:
            step_col, next_col, delta_col = -1, (laser_col * resolution - laser_x) / dx, -resolution / dx
        else:
            step_col, next_col, delta_col = 0, math.inf, math.inf
        if dy > 0.0:
            step_row, next_row, delta_row = 1, ((laser_row + 1) * resolution - laser_y) / dy, resolution / dy
        elif dy < 0.0:
            step_row, next_row, delta_row = -1, (laser_row * resolution - laser_y) / dy, -resolution / dy
        else:
            step_row, next_row, delta_row = 0, math.inf, math.inf
        # The end point's cell, as a return there would mark it (the same expressions as above).
        end_col = int(math.floor((laser_x + length * dx) / resolution))
        end_row = int(math.floor((laser_y + length * dy) / resolution))
        col, row = laser_col, laser_row
        stored_col, stored_row = col % cells, row % cells
        while origin_col <= col < origin_col + cells and origin_row <= row < origin_row + cells:
            if col == end_col and row == end_row:
                break
            if stamp[stored_row, stored_col] < lowered and log_odds[stored_row, stored_col] <= 0.0:
                log_odds[stored_row, stored_col] = max(log_odds[stored_row, stored_col] - miss_log_odds, min_log_odds)
                stamp[stored_row, stored_col] = lowered
            leave = min(next_col, next_row)  # where the beam leaves this cell
            if leave > length:
                break  # rounding took the traversal past the end point's cell
            if next_col <= leave:
                col += step_col
                stored_col = _wrap(stored_col + step_col, cells)
                next_col += delta_col
            if next_row <= leave:
                row += step_row
                stored_row = _wrap(stored_row + step_row, cells)
                next_row += delta_row
    middle = angle_min + 0.5 * (beams - 1) * angle_increment
    reach = int(math.ceil(clear_max_range / resolution))
    col_low, col_high = max(laser_col - reach, origin_col), min(laser_col + reach + 1, origin_col + cells)
    for row in range(max(laser_row - reach, origin_row), min(laser_row + reach + 1, origin_row + cells)):
        stored_row = row % cells
        stored_col = _wrap(col_low % cells - 1, cells)  # col_low - 1: the loop steps before it looks
        for _ in range(col_low, col_high):
            stored_col = _wrap(stored_col + 1, cells)
            if log_odds[stored_row, stored_col] <= 0.0 or stamp[stored_row, stored_col] >= guarded:
                continue
            offset_x = hit_x[stored_row, stored_col] - laser_x
            offset_y = hit_y[stored_row, stored_col] - laser_y
            bearing = math.atan2(offset_y, offset_x) - laser_yaw - middle
            bearing = math.atan2(math.sin(bearing), math.cos(bearing))
            # The return lies between beam and beam + 1.
            beam = int(math.floor(bearing / angle_increment + 0.5 * (beams - 1)))
            distance = math.hypot(offset_x, offset_y)
            if 0 <= beam < beams - 1 and distance < free_lengths[beam] and distance < free_lengths[beam + 1]:
                log_odds[stored_row, stored_col] = max(log_odds[stored_row, stored_col] - miss_log_odds, min_log_odds)
                if log_odds[stored_row, stored_col] < occupied_log_odds:
                    reported[stored_row, stored_col] = False


class LocalMap:
    """The rolling grid, its update from a scan and the queries of the monitor and the planner."""

    def __init__(self, config: LocalMapConfig = LocalMapConfig()):
        self.config = config
        cells = config.cells
        self._log_odds = np.zeros((cells, cells), dtype=np.float32)
        self._hit_x = np.full((cells, cells), np.nan)
        self._hit_y = np.full((cells, cells), np.nan)
        self._reported = np.zeros((cells, cells), dtype=bool)
        self._stamp = np.zeros((cells, cells), dtype=np.int64)
        self._arrived = np.full((cells, cells), NEVER, dtype=np.int32)
        self._since = np.zeros((cells, cells), dtype=np.int32)
        self._unseen = np.zeros((cells, cells), dtype=np.bool_)
        self._scans = 0
        self._epoch = 0             # the scan count when the map was last empty (made or reset)
        self.latest_usable_fraction = 1.0   # of the latest scan's beams, those a return or free (below)
        self.latest_footprint_ranges = np.empty(0)   # the latest scan's returns nearer than mark_min_range_m
        self._origin_col = self._origin_row = -(cells // 2)  # centred on the map frame's origin (the start)
        self._trees = {}

    @property
    def resolution_m(self) -> float:
        return self.config.resolution_m

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns) = (OccupancyGrid info.height, info.width); rows run along y."""
        return self._log_odds.shape

    @property
    def origin_xy(self) -> tuple[float, float]:
        """Map-frame position of the window's corner cell (row 0, column 0) corner: OccupancyGrid info.origin."""
        return self._origin_col * self.config.resolution_m, self._origin_row * self.config.resolution_m

    @property
    def memory_bytes(self) -> int:
        """Bytes held by the grid's arrays: fixed by the configuration."""
        return sum(array.nbytes for array in (self._log_odds, self._hit_x, self._hit_y, self._reported, self._stamp,
                                              self._arrived, self._since, self._unseen))

    def reset(self):
        """Forget everything (the window stays where it is)."""
        self._epoch = self._scans
        self._log_odds[:] = 0.0
        self._hit_x[:] = np.nan
        self._hit_y[:] = np.nan
        self._reported[:] = False
        self._arrived[:] = NEVER
        self._trees.clear()

    def update(self, ranges, angle_min, angle_increment, range_min, range_max, laser_pose):
        """Integrate one LaserScan (its fields, REP 117 ranges) taken from laser_pose = (x, y, yaw) in the map frame."""
        ranges = np.ascontiguousarray(ranges, dtype=np.float64).reshape(-1)
        for name, value in (('angle_min', angle_min), ('angle_increment', angle_increment),
                            ('range_min', range_min), ('range_max', range_max)):
            if not math.isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
        if not 0.0 <= range_min < range_max:
            raise ValueError(f'need 0 <= range_min < range_max, got {range_min!r}, {range_max!r}')
        if angle_increment == 0.0:
            raise ValueError('angle_increment must not be 0')
        if angle_increment < 0.0:  # a clockwise scan: the same beams, counter-clockwise
            angle_min, angle_increment = angle_min + (ranges.size - 1) * angle_increment, -angle_increment
            ranges = np.ascontiguousarray(ranges[::-1])
        laser_x, laser_y, laser_yaw = (float(value) for value in laser_pose)
        if not all(math.isfinite(value) for value in (laser_x, laser_y, laser_yaw)):
            raise ValueError(f'laser_pose must be finite, got {laser_pose!r}')
        self._follow(laser_x, laser_y)
        self._scans += 1
        # The beams that mark or clear (_integrate_scan): a range >= range_min and > 0, +inf included. The
        # rest (NaN, -inf, 0, under range_min) say nothing; a laser inside a body returns only those.
        returns = (ranges >= range_min) & (ranges > 0.0)
        self.latest_usable_fraction = float(np.count_nonzero(returns) / ranges.size) if ranges.size else 0.0
        config = self.config
        # Kept for the monitor: the map marks none of them, so no body is tracked inside the footprint.
        self.latest_footprint_ranges = ranges[returns & (ranges <= range_max) & (ranges < config.mark_min_range_m)]
        _integrate_scan(ranges, float(angle_min), float(angle_increment), float(range_min), float(range_max),
                        laser_x, laser_y, laser_yaw, self._origin_col, self._origin_row, config.resolution_m,
                        config.mark_min_range_m, config.mark_max_range_m, config.clear_max_range_m,
                        config.guard_cells,
                        config.hit_log_odds, config.miss_log_odds, config.min_log_odds, config.max_log_odds,
                        config.occupied_log_odds, config.free_log_odds, 3 * self._scans, self._scans,
                        self._log_odds, self._hit_x, self._hit_y, self._reported, self._stamp, self._arrived,
                        self._since, self._unseen)
        self._trees.clear()

    def _follow(self, x, y):
        """Re-centre the window on (x, y) if that is farther than recentre_distance_m from the window's centre.

        The window moves by whole cells and its cells keep their map positions: only the cells that leave it
        are forgotten, and their storage holds the cells that enter (_stamp needs no clearing: only the values
        of the scan being integrated matter, and every older one is smaller).
        """
        config = self.config
        origin_x, origin_y = self.origin_xy
        centre_x, centre_y = origin_x + config.size_m / 2, origin_y + config.size_m / 2
        if math.hypot(x - centre_x, y - centre_y) <= config.recentre_distance_m:
            return
        cells = config.cells
        new_col = math.floor(x / config.resolution_m) - cells // 2
        new_row = math.floor(y / config.resolution_m) - cells // 2
        entering_cols = _entering(self._origin_col, new_col, cells)
        entering_rows = _entering(self._origin_row, new_row, cells)
        for array, unknown in ((self._log_odds, 0.0), (self._hit_x, np.nan), (self._hit_y, np.nan),
                               (self._reported, False), (self._arrived, NEVER)):
            array[:, entering_cols] = unknown
            array[entering_rows, :] = unknown
        self._origin_col, self._origin_row = new_col, new_row

    def _stored(self, global_low, global_high, origin):
        """Storage indices of the global indices global_low .. global_high - 1 clipped to the window."""
        cells = self.config.cells
        return np.arange(max(global_low, origin), min(global_high, origin + cells)) % cells

    def _cell_index(self, points):
        """Storage (row, column) index arrays of the cells holding points (N, 2) in the window."""
        resolution, cells = self.config.resolution_m, self.config.cells
        return (np.floor(points[:, 1] / resolution).astype(np.int64) % cells,
                np.floor(points[:, 0] / resolution).astype(np.int64) % cells)

    def _occupied(self):
        return self._log_odds >= self.config.occupied_log_odds

    def moved_in_points(self, centre_xy, radius_m, within_scans, apart_m=0.0) -> np.ndarray:
        """(N, 2) returns of the occupied cells within radius_m of centre_xy that something moved into during the
        last within_scans scans: their return landed where the map had seen free space (l <= free_log_odds),
        and no return within apart_m (<=) of it belongs to the room: a cell occupied for longer than that
        (within_scans: what has stood that long is part of the room, and a walker covers a cell for less) or,
        while the map is new (its first within_scans scans since it was made or reset), one whose return made
        it occupied out of space never observed.

        A static surface is first seen in unknown cells, so this marks what moves (a person's front as it walks
        on); something that stays put leaves this set within_scans scans after it stopped. A surface newly seen
        from another side (the back of a box as the robot walks past it; cells next to an edge that grazing
        beams had lowered, then a noisy return hit) lies next to the cells of the object seen before: apart_m
        leaves those out. While the map is new nothing is within_scans old, so the room's cells first seen in
        unknown space count instead (without them, the monitor yielded to the paper room's cylinder in 4
        missions of 20, 0.15-0.5 s after the goal); a body seen then counts as moving once it has walked
        apart_m from the cells it was first seen in. Later, a body coming into view out of space never seen
        (from behind the robot as it turns) counts as moving at once, as before."""
        if isinstance(within_scans, bool) or not isinstance(within_scans, int) or within_scans < 1:
            raise ValueError(f'within_scans must be an integer >= 1, got {within_scans!r}')
        if not (math.isfinite(apart_m) and apart_m >= 0.0):
            raise ValueError(f'apart_m must be finite >= 0, got {apart_m!r}')
        points = self.occupied_points(centre_xy, radius_m + apart_m)
        if not len(points):
            return points
        index = self._cell_index(points)
        horizon = self._scans - within_scans
        # the room seen while the map was new: nothing in it is within_scans old yet
        first_seen = self._unseen[index] & (self._since[index] <= self._epoch + within_scans)
        old = (self._since[index] <= horizon) | first_seen
        cx, cy = (float(value) for value in centre_xy)
        moved = (self._arrived[index] > horizon) & (np.hypot(points[:, 0] - cx, points[:, 1] - cy) <= radius_m)
        if apart_m > 0.0 and moved.any() and old.any():
            near_old = cKDTree(points[old]).query(points[moved], distance_upper_bound=apart_m)[0] <= apart_m
            moved[np.flatnonzero(moved)[near_old]] = False
        return points[moved]

    def moved_in_window(self, within_scans, apart_m=0.0) -> np.ndarray:
        """moved_in_points over the whole window: a circle round its centre that holds every cell."""
        rows, cols = self.shape
        half = 0.5 * self.config.resolution_m * np.array([cols, rows], dtype=float)
        return self.moved_in_points(np.asarray(self.origin_xy, dtype=float) + half,
                                    float(np.hypot(*half)) + self.config.resolution_m, within_scans, apart_m)

    def hit_by_latest_scan(self, points_xy) -> np.ndarray:
        """For each of points_xy (the map's own returns): did the latest scan hit its cell (the surface seen
        now, not a cell left in the shadow of what moved on)?"""
        points = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        return self._stamp[self._cell_index(points)] == 3 * self._scans + 2   # scan_stamp + 2: hit (_integrate_scan)

    def occupied_points(self, centre_xy=None, radius_m=None) -> np.ndarray:
        """(N, 2) map-frame positions of the latest return of every occupied cell (within radius_m of centre_xy)."""
        if (centre_xy is None) != (radius_m is None):
            raise ValueError('give both centre_xy and radius_m, or neither')
        if centre_xy is None:
            occupied = self._occupied()
            return np.column_stack([self._hit_x[occupied], self._hit_y[occupied]])
        cx, cy = (float(value) for value in centre_xy)
        if not (math.isfinite(cx) and math.isfinite(cy) and math.isfinite(radius_m) and radius_m >= 0):
            raise ValueError(f'centre_xy must be finite and radius_m finite >= 0, got {centre_xy!r}, {radius_m!r}')
        resolution = self.config.resolution_m
        rows = self._stored(math.floor((cy - radius_m) / resolution), math.floor((cy + radius_m) / resolution) + 1,
                            self._origin_row)
        cols = self._stored(math.floor((cx - radius_m) / resolution), math.floor((cx + radius_m) / resolution) + 1,
                            self._origin_col)
        near = np.ix_(rows, cols)
        occupied = self._log_odds[near] >= self.config.occupied_log_odds
        points = np.column_stack([self._hit_x[near][occupied], self._hit_y[near][occupied]])
        return points[np.hypot(points[:, 0] - cx, points[:, 1] - cy) <= radius_m]

    def occupancy_grid(self) -> np.ndarray:
        """The int8 data of a nav_msgs/OccupancyGrid: row-major, row = y, 100 occupied, 0 free, -1 unknown."""
        data = np.full(self.shape, -1, dtype=np.int8)
        data[self._log_odds <= self.config.free_log_odds] = 0
        data[self._occupied()] = 100
        cells = self.config.cells
        return np.roll(data, (-(self._origin_row % cells), -(self._origin_col % cells)), axis=(0, 1)).reshape(-1)

    def distance_to_occupied(self, points_xy) -> np.ndarray:
        """Distance [m] from each (x, y) to the nearest occupied cell's return; inf where the map holds none."""
        return self._nearest(points_xy, reported_only=False)

    def mark_reported(self, centre_xy, radius_m):
        """Flag the occupied cells whose return lies within radius_m (<=) of centre_xy as reported in an alert."""
        points = self.occupied_points(centre_xy, radius_m)
        resolution, cells = self.config.resolution_m, self.config.cells
        self._reported[np.floor(points[:, 1] / resolution).astype(np.int64) % cells,
                       np.floor(points[:, 0] / resolution).astype(np.int64) % cells] = True
        self._trees.pop(True, None)

    def clear_reported(self):
        """No obstacle is reported any more."""
        self._reported[:] = False
        self._trees.pop(True, None)

    def is_reported(self, points_xy, radius_m) -> np.ndarray:
        """For each (x, y): does the return of a reported occupied cell lie within radius_m (<=) of it?"""
        if not (math.isfinite(radius_m) and radius_m >= 0):
            raise ValueError(f'radius_m must be finite >= 0, got {radius_m!r}')
        return self._nearest(points_xy, reported_only=True) <= radius_m

    def _nearest(self, points_xy, reported_only):
        """Distance from each point to the nearest (reported) occupied cell's return; a k-d tree per map state."""
        points_xy = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        if not np.all(np.isfinite(points_xy)):
            raise ValueError('points_xy must be finite')
        if reported_only not in self._trees:
            cells = self._occupied() & self._reported if reported_only else self._occupied()
            points = np.column_stack([self._hit_x[cells], self._hit_y[cells]])
            self._trees[reported_only] = cKDTree(points) if len(points) else None
        tree = self._trees[reported_only]
        if tree is None or not len(points_xy):
            return np.full(len(points_xy), np.inf)
        return tree.query(points_xy)[0]


def _entering(old_origin, new_origin, cells):
    """Storage indices of the global indices that enter a window of cells moved from old_origin to new_origin."""
    if abs(new_origin - old_origin) >= cells:
        return np.arange(cells)
    if new_origin > old_origin:
        return np.arange(old_origin + cells, new_origin + cells) % cells
    return np.arange(new_origin, old_origin) % cells
