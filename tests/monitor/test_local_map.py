"""The local obstacle map: marking, raytraced clearing, REP 117 readings, the rolling window, queries, flags."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nao_foql_planner.local_map import LocalMap, LocalMapConfig



def coarse(**changes):
    """Cells of 0.25 m (every boundary used below is exact in binary floating point), 24 x 24 of them."""
    return LocalMapConfig(**{'resolution_m': 0.25, 'size_m': 6.0, 'recentre_distance_m': 0.5,
                             'mark_max_range_m': 2.0, 'clear_max_range_m': 2.0, **changes})


COARSE = coarse()
RANGE_MIN, RANGE_MAX = 0.02, 5.6
BEAMS = 667
INCREMENT = math.radians(0.36)
ANGLE_MIN = -0.5 * (BEAMS - 1) * INCREMENT
UNKNOWN, FREE, OCCUPIED = -1, 0, 100


def state(local_map, x, y):
    """Occupancy value (-1, 0, 100) of the cell holding map point (x, y), read from the OccupancyGrid data."""
    grid = local_map.occupancy_grid().reshape(local_map.shape)
    origin_x, origin_y = local_map.origin_xy
    col = math.floor(x / local_map.resolution_m) - round(origin_x / local_map.resolution_m)
    row = math.floor(y / local_map.resolution_m) - round(origin_y / local_map.resolution_m)
    return int(grid[row, col])


def beam(local_map, r, angle=0.0, laser=(0.125, 0.125), range_min=RANGE_MIN, range_max=RANGE_MAX):
    """A one-beam scan."""
    local_map.update([r], angle, 0.01, range_min, range_max, (laser[0], laser[1], 0.0))


def pole_ranges(laser_xy, centre, radius, behind=np.inf):
    """667-beam scan (yaw 0) of one pole; beams that miss it read `behind`."""
    angles = ANGLE_MIN + INCREMENT * np.arange(BEAMS)
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    offset = np.asarray(laser_xy, dtype=float) - centre
    half_b = directions @ offset
    discriminant = half_b ** 2 - (offset @ offset - radius ** 2)
    entry = -half_b - np.sqrt(np.maximum(discriminant, 0.0))
    return np.where((discriminant >= 0) & (entry > 0), entry, behind)


def scan(local_map, ranges, laser=(0.0, 0.0, 0.0)):
    local_map.update(ranges, ANGLE_MIN, INCREMENT, RANGE_MIN, RANGE_MAX, laser)


def sorted_points(points):
    return np.array(sorted(map(tuple, np.asarray(points).reshape(-1, 2)))).reshape(-1, 2)


# --- configuration -------------------------------------------------------------------------------------------

def test_defaults_are_a_bounded_grid():
    local_map = LocalMap()
    assert local_map.shape == (400, 400)
    assert local_map.resolution_m == 0.025
    assert local_map.origin_xy == (-5.0, -5.0)
    assert local_map.memory_bytes == 400 * 400 * (4 + 8 + 8 + 1 + 8 + 4 + 4 + 1)


@pytest.mark.parametrize('changes, message', [
    ({'resolution_m': 0.0}, 'resolution_m must be > 0'),
    ({'resolution_m': math.nan}, 'resolution_m must be a finite number'),
    ({'size_m': True}, 'size_m must be a finite number'),
    ({'size_m': 10.01}, 'whole number'),
    ({'miss_log_odds': -1.0}, 'miss_log_odds must be > 0'),
    ({'free_log_odds': 0.0}, 'log-odds limits'),
    ({'occupied_log_odds': 0.0}, 'log-odds limits'),
    ({'occupied_log_odds': 3.6}, 'log-odds limits'),
    ({'min_log_odds': -0.4}, 'log-odds limits'),
    ({'hit_log_odds': 0.4999}, 'with one return'),
    ({'recentre_distance_m': 0.0499}, 'recentre_distance_m'),
    ({'clear_max_range_m': 4.5}, 'every beam stays inside the window'),
    ({'guard_cells': -1}, 'guard_cells'),
    ({'guard_cells': 1.0}, 'guard_cells'),
    ({'guard_cells': True}, 'guard_cells'),
    ({'mark_min_range_m': -0.01}, 'mark_min_range_m'),
    ({'mark_min_range_m': math.inf}, 'mark_min_range_m must be a finite number'),
    ({'mark_min_range_m': 4.0}, 'mark_min_range_m'),
])
def test_invalid_configurations_are_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        LocalMapConfig(**changes)


def test_configuration_limits_are_inclusive():
    LocalMapConfig(hit_log_odds=0.5)                       # hit == occupied: occupied at once, allowed
    LocalMapConfig(recentre_distance_m=0.05)               # exactly 2 cells
    LocalMapConfig(recentre_distance_m=0.975)              # 0.975 + 4 + 0.025 == 10 / 2
    LocalMapConfig(mark_min_range_m=0.0)                   # every return marks
    LocalMapConfig(mark_min_range_m=math.nextafter(4.0, 0.0))
    with pytest.raises(ValueError, match='inside the window'):
        LocalMapConfig(recentre_distance_m=0.976)


@pytest.mark.parametrize('arguments, message', [
    ((math.nan, 0.01, 0.02, 5.6, (0, 0, 0)), 'angle_min'),
    ((0.0, math.inf, 0.02, 5.6, (0, 0, 0)), 'angle_increment'),
    ((0.0, 0.0, 0.02, 5.6, (0, 0, 0)), 'angle_increment'),
    ((0.0, 0.01, -0.1, 5.6, (0, 0, 0)), 'range_min'),
    ((0.0, 0.01, 5.6, 5.6, (0, 0, 0)), 'range_min'),
    ((0.0, 0.01, 0.02, 5.6, (0, math.nan, 0)), 'laser_pose'),
])
def test_an_unusable_scan_is_refused(arguments, message):
    with pytest.raises(ValueError, match=message):
        LocalMap(COARSE).update([1.0], *arguments)


def test_the_latest_scan_s_usable_fraction_counts_returns_and_free_beams_only():
    """What the monitor calls blind: returns at range_min and +inf count, NaN, -inf, 0 and under range_min
    do not."""
    local_map = LocalMap(COARSE)
    assert local_map.latest_usable_fraction == 1.0          # no scan yet: nothing says the laser is blind
    ranges = [RANGE_MIN, math.inf, 7.0, 1.0, math.nan, -math.inf, 0.0, math.nextafter(RANGE_MIN, 0.0)]
    local_map.update(ranges, 0.0, 0.01, RANGE_MIN, RANGE_MAX, (0.0, 0.0, 0.0))
    assert local_map.latest_usable_fraction == 0.5
    local_map.update([math.nan] * 4, 0.0, 0.01, RANGE_MIN, RANGE_MAX, (0.0, 0.0, 0.0))
    assert local_map.latest_usable_fraction == 0.0


# --- marking and clearing ------------------------------------------------------------------------------------

def test_the_occupancy_grid_is_row_major_with_rows_along_y():
    local_map = LocalMap(COARSE)                        # origin (-3, -3), 24 columns
    beam(local_map, 1.0)                                # return at (1.125, 0.125): row 12, column 16
    beam(local_map, 1.0, angle=math.pi / 2)             # return at (0.125, 1.125): row 16, column 12
    data = local_map.occupancy_grid()
    assert data.dtype == np.int8 and data.shape == (24 * 24,)
    assert set(np.flatnonzero(data == OCCUPIED)) == {12 * 24 + 16, 16 * 24 + 12}
    assert set(np.flatnonzero(data == FREE)) == {12 * 24 + 12 + k for k in range(4)} | {(12 + k) * 24 + 12
                                                                                        for k in range(1, 4)}


def test_a_point_on_a_cell_boundary_belongs_to_the_cell_above_it():
    local_map = LocalMap(COARSE)
    beam(local_map, 0.875)                          # return at x = 1.0: the cell [1.0, 1.25)
    assert state(local_map, 1.1, 0.1) == OCCUPIED
    assert [state(local_map, x, 0.1) for x in (0.1, 0.3, 0.6, 0.8)] == [FREE] * 4
    beam(local_map, 1.125, angle=math.pi)           # return at x = -1.0: the cell [-1.0, -0.75)
    assert state(local_map, -0.9, 0.1) == OCCUPIED
    assert state(local_map, -1.1, 0.1) == UNKNOWN
    assert [state(local_map, x, 0.1) for x in (-0.6, -0.4, -0.1)] == [FREE] * 3


def test_a_return_just_short_of_a_boundary_marks_the_cell_below_it():
    local_map = LocalMap(COARSE)
    beam(local_map, 0.874)
    assert state(local_map, 0.8, 0.1) == OCCUPIED
    assert state(local_map, 1.1, 0.1) == UNKNOWN


def test_an_infinite_reading_clears_up_to_the_clearing_range_and_not_its_end_cell():
    local_map = LocalMap(COARSE)
    beam(local_map, math.inf, laser=(0.0, 0.125))   # free part [0, 2.0): its end point x = 2.0 is in [2.0, 2.25)
    assert [state(local_map, 0.125 + 0.25 * k, 0.1) for k in range(8)] == [FREE] * 8
    assert state(local_map, 2.1, 0.1) == UNKNOWN
    assert state(local_map, -0.1, 0.1) == UNKNOWN


def test_an_infinite_reading_clears_no_farther_than_range_max():
    local_map = LocalMap(COARSE)
    beam(local_map, math.inf, laser=(0.0, 0.125), range_max=1.0)
    assert state(local_map, 0.9, 0.1) == FREE
    assert state(local_map, 1.1, 0.1) == UNKNOWN


def test_a_reading_of_exactly_range_max_is_a_return():
    local_map = LocalMap(COARSE)
    beam(local_map, 1.375, range_max=1.375)         # x = 1.5
    assert state(local_map, 1.6, 0.1) == OCCUPIED


def test_a_reading_beyond_range_max_is_no_return_and_clears_to_range_max():
    local_map = LocalMap(COARSE)
    beam(local_map, math.nextafter(1.375, math.inf), range_max=1.375)
    assert len(local_map.occupied_points()) == 0
    assert state(local_map, 1.4, 0.1) == FREE
    assert state(local_map, 1.6, 0.1) == UNKNOWN    # the cell of the range_max end point


def test_a_return_at_exactly_the_marking_range_is_marked_and_beyond_it_only_clears():
    local_map = LocalMap(COARSE)
    beam(local_map, 2.0, laser=(0.0, 0.125))
    assert state(local_map, 2.1, 0.1) == OCCUPIED
    local_map.reset()
    beam(local_map, math.nextafter(2.0, math.inf), laser=(0.0, 0.125))
    assert len(local_map.occupied_points()) == 0
    assert state(local_map, 1.9, 0.1) == FREE
    assert state(local_map, 2.1, 0.1) == UNKNOWN    # a return is there: its cell is not cleared


def test_a_return_nearer_than_the_marking_minimum_marks_nothing_and_clears_up_to_it():
    local_map = LocalMap(coarse(mark_min_range_m=0.75))
    beam(local_map, math.nextafter(0.75, 0.0), laser=(0.0, 0.125))
    assert len(local_map.occupied_points()) == 0
    assert [state(local_map, x, 0.1) for x in (0.1, 0.4)] == [FREE] * 2
    assert state(local_map, 0.6, 0.1) == UNKNOWN    # the return's own cell: nothing says it is free
    assert local_map.latest_usable_fraction == 1.0  # a return, if one the map does not keep: the laser sees
    beam(local_map, 0.75, laser=(0.0, 0.125))
    assert state(local_map, 0.8, 0.1) == OCCUPIED


def test_the_latest_scan_s_returns_inside_the_footprint_are_kept_for_the_monitor():
    """The map keeps them nowhere else; the monitor stands the robot for them (something overlaps it)."""
    local_map = LocalMap(coarse(mark_min_range_m=0.75))
    assert local_map.latest_footprint_ranges.size == 0
    below = math.nextafter(0.75, 0.0)
    ranges = [RANGE_MIN, below, 0.75, math.inf, math.nan, 0.0, math.nextafter(RANGE_MIN, 0.0), -math.inf]
    local_map.update(ranges, 0.0, 0.01, RANGE_MIN, RANGE_MAX, (0.0, 0.0, 0.0))
    assert local_map.latest_footprint_ranges.tolist() == [RANGE_MIN, below]
    local_map.update([1.0], 0.0, 0.01, RANGE_MIN, RANGE_MAX, (0.0, 0.0, 0.0))
    assert local_map.latest_footprint_ranges.size == 0


def test_returns_inside_the_robot_s_footprint_are_not_marked_by_default():
    """A body overlapping the standing robot (the simulator's walk through it) gives range_min returns; marked,
    they were cells at the robot's own place that no beam had seen free first, so never moving: the room, for
    the monitor and the planner's goal checks (docs/planner.md)."""
    local_map = LocalMap()
    assert LocalMapConfig().mark_min_range_m == 0.15
    scan(local_map, np.full(BEAMS, RANGE_MIN))
    scan(local_map, np.full(BEAMS, math.nextafter(0.15, 0.0)))
    assert len(local_map.occupied_points()) == 0
    scan(local_map, np.full(BEAMS, 0.15))
    assert len(local_map.occupied_points((0.0, 0.0), 0.2)) > 0


def test_a_return_beyond_the_clearing_range_clears_to_the_clearing_range():
    local_map = LocalMap(LocalMapConfig(resolution_m=0.25, size_m=6.0, recentre_distance_m=0.5,
                                        mark_max_range_m=2.0, clear_max_range_m=1.0))
    beam(local_map, 1.5, laser=(0.0, 0.125))
    assert state(local_map, 0.9, 0.1) == FREE
    assert [state(local_map, x, 0.1) for x in (1.1, 1.4)] == [UNKNOWN] * 2
    assert state(local_map, 1.6, 0.1) == OCCUPIED


def test_a_reading_of_exactly_range_min_is_a_return():
    local_map = LocalMap(COARSE)
    beam(local_map, 0.25, laser=(0.0, 0.125), range_min=0.25)
    assert state(local_map, 0.3, 0.1) == OCCUPIED
    assert state(local_map, 0.1, 0.1) == FREE


@pytest.mark.parametrize('reading, range_min', [
    (math.nan, RANGE_MIN), (-math.inf, RANGE_MIN), (0.0, RANGE_MIN), (0.0, 0.0), (-1.0, 0.0),
    (math.nextafter(0.25, 0.0), 0.25)])
def test_an_erroneous_reading_marks_and_clears_nothing(reading, range_min):
    local_map = LocalMap(COARSE)
    local_map.update([0.875] * 3, -0.01, 0.01, RANGE_MIN, RANGE_MAX, (0.125, 0.125, 0.0))
    grid, points = local_map.occupancy_grid(), local_map.occupied_points()
    for _ in range(6):
        local_map.update([reading] * 3, -0.01, 0.01, range_min, RANGE_MAX, (0.125, 0.125, 0.0))
    np.testing.assert_array_equal(local_map.occupancy_grid(), grid)
    np.testing.assert_array_equal(local_map.occupied_points(), points)


def test_one_return_counts_fully_even_in_a_firmly_free_cell():
    """An obstacle that walks into free space is as occupied as one seen in unknown space: 3 scans to clear."""
    local_map = LocalMap()
    for _ in range(10):
        scan(local_map, np.full(BEAMS, 3.0))            # free at the clamp (-2.0) up to the wall
    scan(local_map, pole_ranges((0.0, 0.0), (1.0, 0.0), 0.05, behind=3.0))
    points = local_map.occupied_points((1.0, 0.0), 0.06)
    assert len(points) > 3
    assert all(state(local_map, x, y) == OCCUPIED for x, y in points)
    for _ in range(2):
        scan(local_map, np.full(BEAMS, 3.0))
    np.testing.assert_array_equal(local_map.occupied_points((1.0, 0.0), 0.06), points)
    scan(local_map, np.full(BEAMS, 3.0))
    assert len(local_map.occupied_points((1.0, 0.0), 0.06)) == 0


def test_a_cell_is_lowered_once_per_scan_however_many_beams_cross_it():
    local_map = LocalMap(coarse(free_log_odds=-1.5))   # free after two misses
    fan = [math.inf] * 11                              # 11 beams through the laser's cell and its neighbours
    local_map.update(fan, -0.05, 0.01, RANGE_MIN, RANGE_MAX, (0.125, 0.125, 0.0))
    assert state(local_map, 0.375, 0.125) == UNKNOWN
    local_map.update(fan, -0.05, 0.01, RANGE_MIN, RANGE_MAX, (0.125, 0.125, 0.0))
    assert state(local_map, 0.375, 0.125) == FREE


@pytest.mark.parametrize('guard_cells', [0, 2])
@pytest.mark.parametrize('seen, scans_to_clear', [(1, 3), (5, 4)])
def test_an_obstacle_that_leaves_is_cleared_after_the_stated_number_of_scans(guard_cells, seen, scans_to_clear):
    """Defaults: hit +2.5, miss -1.0, clamp 3.5, occupied >= 0.5: a cell seen once clears after 3 scans, a
    cell seen twice or more (at the clamp) after 4."""
    local_map = LocalMap(LocalMapConfig(guard_cells=guard_cells))
    for _ in range(seen):
        scan(local_map, pole_ranges((0.0, 0.0), (1.0, 0.2), 0.05, behind=3.0))
    cells = len(local_map.occupied_points((1.0, 0.2), 0.06))
    assert cells > 3
    for _ in range(scans_to_clear - 1):
        scan(local_map, np.full(BEAMS, 3.0))
    assert len(local_map.occupied_points((1.0, 0.2), 0.06)) == cells
    scan(local_map, np.full(BEAMS, 3.0))
    assert len(local_map.occupied_points((1.0, 0.2), 0.06)) == 0


def test_a_moving_obstacle_leaves_no_trail():
    local_map = LocalMap()
    for step in range(40):                              # 0.3 m/s at 10 Hz, across the view 1 m ahead
        centre = (1.0, -0.6 + 0.03 * step)
        scan(local_map, pole_ranges((0.0, 0.0), centre, 0.05, behind=3.0))
        points = local_map.occupied_points((1.0, 0.0), 1.0)
        # Left behind: at most 4 scans of motion (the clearing) plus the guard (2 cells) beyond its radius.
        trail = np.hypot(points[:, 0] - centre[0], points[:, 1] - centre[1]) > 0.05 + 0.03 * 4 + 0.05
        assert not trail.any(), (step, points[trail])
    assert len(local_map.occupied_points((1.0, 0.6), 0.06)) > 0


def test_a_remembered_return_is_lowered_only_by_the_beams_on_both_sides_of_it_reaching_past_it():
    laser = (0.125, 0.125, 0.0)

    def cleared_by(ranges, angle_min, clear_max_range_m=2.0):
        local_map = LocalMap(coarse(guard_cells=0, clear_max_range_m=clear_max_range_m))
        for _ in range(2):                                  # at the clamp: 4 scans to clear
            local_map.update([1.0], 0.0, 0.01, RANGE_MIN, RANGE_MAX, laser)  # return at (1.125, 0.125), 1 m
        assert state(local_map, 1.125, 0.125) == OCCUPIED
        for _ in range(4):
            local_map.update(ranges, angle_min, 0.02, RANGE_MIN, RANGE_MAX, laser)
        return state(local_map, 1.125, 0.125) != OCCUPIED

    assert cleared_by([math.inf, math.inf], -0.01)      # between two beams whose free parts pass it
    assert not cleared_by([math.inf, 0.5], -0.01)       # one of them stops short: the edge of a silhouette
    assert not cleared_by([math.inf], 0.0)              # a beam through it with no beam on its other side
    assert not cleared_by([math.inf, math.inf], 0.05)   # beams through its cell, but both beside it
    assert cleared_by([math.inf, math.inf], -0.01, clear_max_range_m=math.nextafter(1.0, 2.0))
    assert not cleared_by([math.inf, math.inf], -0.01, clear_max_range_m=1.0)  # free up to it, not beyond


@pytest.mark.parametrize('guard_cells, surface_at, kept', [(2, 1.5, True), (2, 1.75, False), (0, 1.5, False)])
def test_a_return_within_guard_cells_of_a_new_return_is_not_lowered(guard_cells, surface_at, kept):
    """A noisy return in front of the surface stays while the surface is seen within guard_cells of it."""
    local_map = LocalMap(coarse(guard_cells=guard_cells))
    laser = (0.125, 0.125, 0.0)
    local_map.update([1.0], 0.01, 0.01, RANGE_MIN, RANGE_MAX, laser)         # column 4
    for _ in range(4):                                                      # 1.5 m: column 6, 1.75 m: 7
        local_map.update([surface_at] * 3, -0.02, 0.02, RANGE_MIN, RANGE_MAX, laser)
    assert (state(local_map, 1.1, 0.1) == OCCUPIED) == kept


# --- the paper's objects seen from a robot walking past them -------------------------------------------------

def paper_walk(line_y, xs, noise, seed=0, local_map=None):
    """Walk along y = line_y (laser heading +x) past the paper's cylinder and box; yield (map, scenario) per scan."""
    from nao_foql_sim.scenario import load_scenario
    scenario = load_scenario('paper_two_obstacles')
    rng = np.random.default_rng(seed)
    local_map = LocalMap() if local_map is None else local_map
    angles = ANGLE_MIN + INCREMENT * np.arange(BEAMS)
    for x in xs:
        ranges = scenario.ray_ranges((x, line_y), angles, RANGE_MAX)
        finite = np.isfinite(ranges)
        ranges[finite] += noise * rng.standard_normal(np.count_nonzero(finite))
        local_map.update(ranges, ANGLE_MIN, INCREMENT, RANGE_MIN, RANGE_MAX, (x, line_y, 0.0))
        yield local_map, scenario


def cells_of(points, resolution):
    return set(map(tuple, np.floor(np.asarray(points) / resolution).astype(int)))


def surface_cells_kept(walk):
    """Every cell holding a true surface point that was ever occupied stays occupied, nothing else is; how many."""
    seen = set()
    for local_map, scenario in walk:
        resolution = local_map.resolution_m
        true_cells = cells_of(scenario.surface_points(0.001), resolution)
        points = local_map.occupied_points()
        occupied = cells_of(points, resolution)
        seen |= occupied & true_cells
        assert seen <= occupied, f'eroded: {sorted(seen - occupied)}'
        assert np.all(np.abs(scenario.clearance(points)) <= 0.05)   # returns have 1 cm noise
    return len(seen)


@pytest.mark.parametrize('line_y', [0.3, 0.45, -0.7])
def test_walking_past_the_paper_objects_keeps_every_surface_cell_seen(line_y):
    assert surface_cells_kept(paper_walk(line_y, np.arange(-0.5, 2.5, 0.01), noise=0.01)) > 30


@pytest.mark.slow
@pytest.mark.parametrize('line_y', [0.15, 0.3, 0.45, -0.55, -0.7])
@pytest.mark.parametrize('step, noise', [(0.005, 0.0), (0.005, 0.01), (0.02, 0.01)])
def test_walking_past_the_paper_objects_at_other_speeds_and_lines(line_y, step, noise):
    assert surface_cells_kept(paper_walk(line_y, np.arange(-0.5, 2.5, step), noise=noise, seed=int(100 * step))) > 30


@pytest.mark.slow
def test_standing_next_to_the_paper_objects_keeps_every_surface_cell_seen():
    from nao_foql_sim.scenario import load_scenario
    scenario = load_scenario('paper_two_obstacles')
    seen = []
    for x in np.arange(0.0, 2.01, 0.25):
        for line_y in (-0.75, -0.5, 0.2, 0.35, 0.5, 0.8):
            if scenario.clearance(np.array([x, line_y]))[0] >= 0.15:
                seen.append(surface_cells_kept(paper_walk(line_y, np.full(60, x), noise=0.01, seed=int(10 * x))))
    assert len(seen) > 40 and np.median(seen) > 20


# --- points, queries and the reported flags ------------------------------------------------------------------

def test_the_points_are_the_latest_exact_returns():
    local_map = LocalMap()
    rng = np.random.default_rng(3)
    ranges = rng.uniform(0.3, 3.5, BEAMS)
    laser = (0.31, -0.17, 0.4)
    scan(local_map, ranges, laser)
    angles = laser[2] + ANGLE_MIN + np.arange(BEAMS) * INCREMENT
    returns = np.column_stack([laser[0] + ranges * np.cos(angles), laser[1] + ranges * np.sin(angles)])
    points = local_map.occupied_points()
    # Each occupied cell holds the last return that fell into it (beams are integrated in order).
    latest = {}
    for point in returns:
        latest[tuple(np.floor(point / 0.025).astype(int))] = point
    expected = np.array(sorted(map(tuple, latest.values())))
    assert len(points) == len(expected)
    np.testing.assert_allclose(np.array(sorted(map(tuple, points))), expected, rtol=0, atol=1e-12)


def test_occupied_points_within_a_radius_include_the_exact_threshold():
    local_map = LocalMap(COARSE)
    beam(local_map, 1.0, laser=(0.0, 0.125))          # return at (1.0, 0.125)
    np.testing.assert_array_equal(local_map.occupied_points((0.5, 0.125), 0.5), [[1.0, 0.125]])
    assert len(local_map.occupied_points((0.5, 0.125), math.nextafter(0.5, 0.0))) == 0
    assert len(local_map.occupied_points((-2.9, 0.0), 0.1)) == 0
    with pytest.raises(ValueError, match='both'):
        local_map.occupied_points((0.0, 0.0))


def test_distance_to_occupied():
    local_map = LocalMap(COARSE)
    assert local_map.distance_to_occupied([[0.0, 0.0], [1.0, 1.0]]).tolist() == [math.inf, math.inf]
    beam(local_map, 1.0, laser=(0.0, 0.125))
    np.testing.assert_allclose(local_map.distance_to_occupied([[1.0, 0.625], [0.0, 0.125]]), [0.5, 1.0])
    with pytest.raises(ValueError, match='finite'):
        local_map.distance_to_occupied([[math.nan, 0.0]])


def test_reported_flags():
    local_map = LocalMap(COARSE)
    beam(local_map, 1.0, laser=(0.0, 0.0))                 # returns at (1.0, 0.0) and (1.0, 0.5)
    beam(local_map, 1.0, laser=(0.0, 0.5))
    queries = [(1.0, 0.125), (1.0, 0.5), (1.0, 0.375)]
    assert not local_map.is_reported(queries, 0.125).any()
    local_map.mark_reported((1.25, 0.0), math.nextafter(0.25, 0.0))
    assert not local_map.is_reported(queries, 0.125).any()
    local_map.mark_reported((1.25, 0.0), 0.25)             # (1.0, 0.0) only: it lies at exactly 0.25
    assert local_map.is_reported(queries, 0.125).tolist() == [True, False, False]
    assert local_map.is_reported(queries, math.nextafter(0.125, 0.0)).tolist() == [False, False, False]
    local_map.clear_reported()
    assert not local_map.is_reported(queries, 1.0).any()


def test_a_cell_that_stops_being_occupied_loses_its_flag():
    local_map = LocalMap()
    pole = pole_ranges((0.0, 0.0), (1.0, 0.0), 0.05, behind=3.0)
    scan(local_map, pole)
    local_map.mark_reported((1.0, 0.0), 0.1)
    assert local_map.is_reported([[0.95, 0.0]], 0.01)[0]
    for _ in range(3):
        scan(local_map, np.full(BEAMS, 3.0))
    scan(local_map, pole)                                  # the same cells occupied again, not reported
    assert not local_map.is_reported([[0.95, 0.0]], 0.05)[0]


def test_reset_forgets_everything():
    local_map = LocalMap()
    scan(local_map, pole_ranges((0.0, 0.0), (1.0, 0.0), 0.05, behind=3.0))
    local_map.mark_reported((1.0, 0.0), 0.2)
    local_map.reset()
    assert len(local_map.occupied_points()) == 0
    assert np.all(local_map.occupancy_grid() == UNKNOWN)
    assert local_map.distance_to_occupied([[1.0, 0.0]])[0] == math.inf
    assert not local_map.is_reported([[0.95, 0.0]], 1.0)[0]


def test_a_clockwise_scan_is_the_same_scan():
    ranges = np.random.default_rng(0).uniform(0.3, 3.0, BEAMS)
    counter_clockwise, clockwise = LocalMap(), LocalMap()
    scan(counter_clockwise, ranges)
    clockwise.update(ranges[::-1], -ANGLE_MIN, -INCREMENT, RANGE_MIN, RANGE_MAX, (0.0, 0.0, 0.0))
    np.testing.assert_array_equal(clockwise.occupancy_grid(), counter_clockwise.occupancy_grid())
    np.testing.assert_allclose(clockwise.occupied_points(), counter_clockwise.occupied_points(), atol=1e-12)


# --- the rolling window --------------------------------------------------------------------------------------

def test_recentring_keeps_map_positions_and_forgets_what_leaves():
    local_map = LocalMap(COARSE)                           # 24 x 24 cells of 0.25 m, origin (-3, -3)
    unknown = [math.nan] * 3
    local_map.update([2.0] * 3, math.pi - 0.01, 0.01, RANGE_MIN, RANGE_MAX, (-0.375, 0.125, 0.0))
    leaving = local_map.occupied_points()                  # around (-2.375, 0.125): column -10
    local_map.update([1.0], 0.0, 0.01, RANGE_MIN, RANGE_MAX, (0.375, 0.125, 0.0))  # return at (1.375, 0.125)
    kept = local_map.occupied_points((1.375, 0.125), 0.01)
    assert len(leaving) == 1 and len(kept) == 1 and local_map.origin_xy == (-3.0, -3.0)
    local_map.update(unknown, 0.0, 0.01, RANGE_MIN, RANGE_MAX, (0.875, 0.125, 0.0))    # 0.88 m off the centre
    assert local_map.origin_xy == (-2.25, -3.0)            # the laser's cell is the centre cell again
    np.testing.assert_array_equal(local_map.occupied_points(), kept)                  # column -10 has left
    assert state(local_map, 1.375, 0.125) == OCCUPIED      # not shifted by a cell either way
    assert state(local_map, 1.125, 0.125) == FREE
    assert state(local_map, 1.625, 0.125) == UNKNOWN
    assert state(local_map, 3.625, 0.125) == UNKNOWN       # entered where column -10 was stored
    assert state(local_map, -1.875, 0.125) == FREE         # what scan 1 cleared and is still inside
    local_map.update(unknown, 0.0, 0.01, RANGE_MIN, RANGE_MAX, (2.125, 2.125, 0.0))
    assert local_map.origin_xy == (-1.0, -1.0)
    np.testing.assert_array_equal(local_map.occupied_points(), kept)
    grid = local_map.occupancy_grid().reshape(local_map.shape)
    assert np.count_nonzero(grid == OCCUPIED) == 1
    assert np.count_nonzero(grid == FREE) == 3 + 4        # columns -4..-2 of scan 1, 1..4 of scan 2
    local_map.update(unknown, 0.0, 0.01, RANGE_MIN, RANGE_MAX, (-7.0, 9.0, 0.0))  # farther than the window
    assert len(local_map.occupied_points()) == 0
    assert np.all(local_map.occupancy_grid() == UNKNOWN)


def test_the_window_moves_only_when_the_laser_is_farther_than_the_recentre_distance():
    local_map = LocalMap(COARSE)                          # centre (0, 0), recentre_distance_m 0.5
    local_map.update([math.nan], 0.0, 0.01, RANGE_MIN, RANGE_MAX, (0.5, 0.0, 0.0))
    assert local_map.origin_xy == (-3.0, -3.0)
    local_map.update([math.nan], 0.0, 0.01, RANGE_MIN, RANGE_MAX, (math.nextafter(0.5, 1.0), 0.0, 0.0))
    assert local_map.origin_xy == (-2.5, -3.0)


@pytest.mark.slow
def test_memory_and_extent_stay_bounded_over_a_long_walk():
    """10,000 scans along a 100 m corridor (walls at y = +-1 m, a pole every metre)."""
    local_map = LocalMap()
    arrays = {name: (value.shape, value.dtype) for name, value in vars(local_map).items()
              if isinstance(value, np.ndarray)}
    memory = local_map.memory_bytes
    angles = ANGLE_MIN + INCREMENT * np.arange(BEAMS)
    with np.errstate(divide='ignore'):
        walls = 1.0 / np.abs(np.sin(angles))
    for step in range(10_000):
        x = 0.01 * step
        ranges = walls
        for pole_x in range(math.floor(x) - 4, math.floor(x) + 6):
            ranges = np.minimum(ranges, pole_ranges((x, 0.0), (pole_x, 0.5), 0.05))
        local_map.update(np.where(ranges <= RANGE_MAX, ranges, np.inf), ANGLE_MIN, INCREMENT, RANGE_MIN,
                         RANGE_MAX, (x, 0.0, 0.0))
    assert {name: (value.shape, value.dtype) for name, value in vars(local_map).items()
            if isinstance(value, np.ndarray)} == arrays
    assert local_map.memory_bytes == memory
    points = local_map.occupied_points()
    origin_x, origin_y = local_map.origin_xy
    assert np.all((points >= (origin_x, origin_y)) & (points < (origin_x + 10.0, origin_y + 10.0)))
    assert points[:, 0].min() > x - 5.5                    # what lies far behind has fallen out
    assert len(local_map.occupied_points((1.0, 0.5), 0.1)) == 0
    on_walls = np.abs(np.abs(points[:, 1]) - 1.0) < 1e-9
    on_poles = np.abs(np.hypot(points[:, 0] - np.round(points[:, 0]), points[:, 1] - 0.5) - 0.05) < 1e-9
    assert np.all(on_walls | on_poles)
    assert np.count_nonzero(on_walls) <= 2 * 2 * 400    # a wall on a cell boundary: two rows of 400 cells
    assert len(local_map.occupied_points((x + 1.0, 0.5), 0.1)) > 0


# --- properties ----------------------------------------------------------------------------------------------

readings = st.one_of(st.floats(0.0, 6.0), st.sampled_from([math.nan, math.inf, -math.inf, 0.0, 0.01, -0.5]))
scans = st.tuples(st.lists(readings, min_size=1, max_size=40), st.floats(-math.pi, math.pi),
                  st.floats(0.005, 0.2), st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-math.pi, math.pi))


@settings(max_examples=60, deadline=None)
@given(st.lists(scans, min_size=1, max_size=6))
def test_every_occupied_point_is_a_return_inside_its_cell(history):
    local_map = LocalMap(COARSE)
    returns = []
    for ranges, angle_min, increment, x, y, yaw in history:
        local_map.update(ranges, angle_min, increment, RANGE_MIN, RANGE_MAX, (x, y, yaw))
        ranges = np.array(ranges)
        angles = yaw + angle_min + increment * np.arange(len(ranges))
        valid = (ranges >= RANGE_MIN) & (ranges <= 2.0)
        returns += list(zip(x + ranges[valid] * np.cos(angles[valid]), y + ranges[valid] * np.sin(angles[valid])))
    points = local_map.occupied_points()
    if len(points):
        distances = np.min(np.hypot(*(points[:, None, :] - np.array(returns)[None]).transpose(2, 0, 1)), axis=1)
        assert distances.max() < 1e-9
        assert all(state(local_map, x, y) == OCCUPIED for x, y in points)


@settings(max_examples=60, deadline=None)
@given(st.lists(scans, min_size=1, max_size=4), st.lists(st.sampled_from([math.nan, -math.inf, 0.0, 0.01, -0.5]),
                                                          min_size=1, max_size=40))
def test_erroneous_readings_never_change_the_map(history, erroneous):
    local_map = LocalMap(COARSE)
    for ranges, angle_min, increment, x, y, yaw in history:
        local_map.update(ranges, angle_min, increment, RANGE_MIN, RANGE_MAX, (x, y, yaw))
    grid, points = local_map.occupancy_grid(), local_map.occupied_points()
    ranges, angle_min, increment, x, y, yaw = history[-1]
    local_map.update(erroneous, angle_min, increment, RANGE_MIN, RANGE_MAX, (x, y, yaw))
    np.testing.assert_array_equal(local_map.occupancy_grid(), grid)
    np.testing.assert_array_equal(local_map.occupied_points(), points)


# --- the numba cache -----------------------------------------------------------------------------------------

FIRST_UPDATE = '''
import numpy as np
from nao_foql_planner.local_map import LocalMap
local_map = LocalMap()
local_map.update(np.linspace(0.5, 3.0, 667), -2.0944, 0.00628, 0.02, 5.6, (0.1, 0.2, 0.3))
print(len(local_map.occupied_points()), int(local_map.occupancy_grid().astype(int).sum()))
'''


@pytest.mark.slow
def test_two_processes_compiling_into_one_empty_cache_at_once(tmp_path):
    """The monitor and the planner start together on a fresh install: both compile and write the cache."""
    env = {**os.environ, 'NUMBA_CACHE_DIR': str(tmp_path)}
    processes = [subprocess.Popen([sys.executable, '-c', FIRST_UPDATE], env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [process.communicate(timeout=120) for process in processes]
    assert [process.returncode for process in processes] == [0, 0], results
    assert results[0][0] == results[1][0]
    assert any(path.suffix == '.nbi' for path in tmp_path.rglob('*'))
    third = subprocess.run([sys.executable, '-c', FIRST_UPDATE], env=env, capture_output=True, text=True,
                           timeout=120)
    assert third.returncode == 0 and third.stdout == results[0][0], third.stderr


# --- returns that moved into seen free space -----------------------------------------------------------------

def test_a_pole_walking_across_seen_free_space_is_moved_in_and_the_room_is_not():
    local_map = LocalMap()
    for _ in range(3):                                   # the room: a static pole, first seen in unknown cells
        scan(local_map, pole_ranges((0.0, 0.0), (1.5, 0.8), 0.05, behind=3.0))
    for step in range(10):                               # a walker at 0.3 m/s crossing seen free space 1 m ahead
        centre = (1.0, -0.6 + 0.03 * step)
        ranges = np.minimum(pole_ranges((0.0, 0.0), centre, 0.1, behind=3.0),
                            pole_ranges((0.0, 0.0), (1.5, 0.8), 0.05, behind=3.0))
        scan(local_map, ranges)
    moved = local_map.moved_in_points((0.0, 0.0), 3.0, 30, 0.15)
    assert len(moved) >= 3
    # on the walker and the trail it leaves (4 scans of motion and the guard), none on the pole
    assert np.all(np.hypot(*(moved - centre).T) < 0.1 + 0.03 * 4 + 0.05)
    assert len(local_map.occupied_points((1.5, 0.8), 0.1)) >= 3


def test_a_reset_map_is_new_again():
    """The room's cells first seen after a reset count as the room, as on a new map."""
    from nao_foql_planner.obstacle_monitor import MonitorConfig
    config = MonitorConfig()
    local_map = LocalMap()
    for _ in range(40):
        scan(local_map, np.full(BEAMS, np.nan))
    local_map.reset()
    worst = max(len(walked.moved_in_points((1.0, 0.0), 3.0, config.moved_in_scans, config.moving_apart_m))
                for walked, _ in paper_walk(0.0, np.arange(0.0, 2.5, 0.016), noise=0.01, local_map=local_map))
    assert worst < config.yield_min_points


def test_a_body_seen_on_the_first_scan_is_moving_once_it_has_walked_apart_from_where_it_was_seen():
    """Its first cells came out of space never observed, so they are the room's (as a static surface's are)
    until cleared: its returns next to them are not moved in, those moving_apart_m (0.15 m) beyond are."""
    local_map = LocalMap()
    counts = []
    for step in range(11):                               # a walker at 0.3 m/s from the map's first scan
        scan(local_map, pole_ranges((0.0, 0.0), (1.0, -0.6 + 0.03 * step), 0.1, behind=3.0))
        counts.append(len(local_map.moved_in_points((0.0, 0.0), 3.0, 30, 0.15)))
    assert counts[:5] == [0] * 5                         # 0.12 m from where it was first seen
    assert counts[10] >= 5                               # 0.3 m: what makes the monitor yield


def test_only_the_cells_the_latest_scan_hit_are_hit_by_it():
    local_map = LocalMap()
    scan(local_map, pole_ranges((0.0, 0.0), (1.0, 0.0), 0.1))
    points = local_map.occupied_points()
    assert len(points) >= 3 and local_map.hit_by_latest_scan(points).all()
    scan(local_map, np.full(BEAMS, np.nan))              # sees nothing: the pole's cells stay, not hit now
    assert len(local_map.occupied_points()) == len(points) and not local_map.hit_by_latest_scan(points).any()


def test_a_body_coming_into_view_out_of_space_never_seen_is_moving_at_once():
    """After the map's first 30 scans: a walker behind the robot's left, never in the 240 degree view, comes
    into it as the robot turns, and walks on into seen free space: its returns are moving from the first
    step (counting its first cells as the room, as while the map is new, hid them for 5 scans)."""
    local_map = LocalMap()
    for _ in range(40):
        scan(local_map, np.full(BEAMS, 3.0))             # heading +x: beyond 120 degrees nothing is seen
    yaw = 0.7                                             # the robot has turned left
    directions = np.column_stack([np.cos(ANGLE_MIN + INCREMENT * np.arange(BEAMS) + yaw),
                                  np.sin(ANGLE_MIN + INCREMENT * np.arange(BEAMS) + yaw)])
    counts = []
    for step in range(5):                                 # 0.3 m/s toward +x
        centre = np.array([-0.8 + 0.03 * step, 0.6])
        half_b = directions @ -centre
        discriminant = half_b ** 2 - (centre @ centre - 0.15 ** 2)
        entry = -half_b - np.sqrt(np.maximum(discriminant, 0.0))
        scan(local_map, np.where((discriminant >= 0) & (entry > 0), entry, 3.0), laser=(0.0, 0.0, yaw))
        counts.append(len(local_map.moved_in_points((0.0, 0.0), 3.0, 30, 0.15)))
    assert counts[0] == 0 and min(counts[1:]) >= 3 and counts[-1] >= 5, counts


def box_ranges(laser_xy, low, high, behind=3.0):
    """667-beam scan (yaw 0) of one axis-aligned box from corner low to corner high; beams that miss it read
    `behind`."""
    angles = ANGLE_MIN + INCREMENT * np.arange(BEAMS)
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    with np.errstate(divide='ignore', invalid='ignore'):
        to_low = (np.asarray(low, dtype=float) - laser_xy) / directions
        to_high = (np.asarray(high, dtype=float) - laser_xy) / directions
    entry = np.nanmax(np.minimum(to_low, to_high), axis=1)
    leave = np.nanmin(np.maximum(to_low, to_high), axis=1)
    return np.where((leave >= entry) & (entry > 0), entry, behind)


@pytest.mark.parametrize('speed, direction', [(0.35, 1.0), (0.35, -1.0), (0.25, 1.0)])
def test_a_box_sliding_along_its_face_across_seen_free_space_is_moving_over_all_of_it(speed, direction):
    """Found tracing a mission (patrol, a goal 0.2 m beside the box's lane): the cells of the box's face toward
    the robot were not moved in, because behind each (1.5 cells along the beam) lay the box's own cells, hit
    a moment earlier by its leading side; they counted as the room in the planner's goal checks (and in the
    monitor's alerts). 34-41 of the returns one scan hits are not moving, at the worst scan.

    With the fix, cells the box leaves in its own shadow (unseen since it hit them) still stay occupied, and
    once their arrival is moved_in_scans old they count as the room until seen again (the slower box: up to 147
    of them at once, in its shadow): the map cannot tell them from a surface that stood there unseen."""
    from nao_foql_planner.obstacle_monitor import MonitorConfig
    config = MonitorConfig()
    local_map = LocalMap()
    for _ in range(40):
        scan(local_map, np.full(BEAMS, 3.0))             # the floor ahead seen free
    not_moving = []
    for step in range(60):                               # a 0.5 m box 0.94 m ahead, scans at 10 Hz
        centre_y = direction * (-1.5 + 0.1 * speed * step)
        scan(local_map, box_ranges((0.0, 0.0), (0.94, centre_y - 0.25), (1.44, centre_y + 0.25)))
        surface = local_map.occupied_points((0.9, 0.0), 2.0)
        surface = surface[local_map.hit_by_latest_scan(surface)]
        moved = local_map.moved_in_points((0.9, 0.0), 2.0, config.moved_in_scans, config.moving_apart_m)
        not_moving.append(len(surface) - len(moved[local_map.hit_by_latest_scan(moved)]))
        assert len(surface) >= 10
    assert max(not_moving) == 0, not_moving


@pytest.mark.parametrize('scans_after, moved', [(29, True), (30, False)])
def test_something_that_stops_leaves_the_moved_in_set_after_the_scans_asked_for(scans_after, moved):
    local_map = LocalMap()
    scan(local_map, np.full(BEAMS, 3.0))                 # everything within 3 m seen free
    ranges = pole_ranges((0.0, 0.0), (1.0, 0.0), 0.1, behind=3.0)
    scan(local_map, ranges)                              # a body steps in and stays
    for _ in range(scans_after):
        scan(local_map, ranges)
    assert (len(local_map.moved_in_points((1.0, 0.0), 0.2, 30)) > 0) == moved
    assert len(local_map.occupied_points((1.0, 0.0), 0.2)) > 0
    with pytest.raises(ValueError, match='within_scans'):
        local_map.moved_in_points((1.0, 0.0), 0.2, 0)


@pytest.mark.parametrize('standing_scans', [0, 40])
@pytest.mark.parametrize('line_y, step', [(0.0, 0.016), (0.02, 0.02), (0.45, 0.016), (-0.7, 0.005), (0.3, 0.02)])
def test_walking_past_the_paper_objects_sees_fewer_moving_returns_than_make_the_robot_yield(line_y, step,
                                                                                            standing_scans):
    """The static room is no moving obstacle: at no scan do yield_min_points (5) returns count as moved in,
    from the map's first scan (a mission's robot starts walking 0.2-0.5 s after it) or after standing 4 s.
    Without apart_m the back of the box, whose cells grazing beams had lowered, gave 4-25 at once; with
    apart_m measured only against cells 30 scans old, the cylinder's edges (cells next to it that grazing
    beams had lowered, then a noisy return hit) gave 5-19 within the first 30 scans: the false yields of 4
    paper missions in 20, 0.15-0.5 s after the goal."""
    from nao_foql_planner.obstacle_monitor import MonitorConfig
    config = MonitorConfig()
    worst = 0
    xs = np.concatenate([np.full(standing_scans, 0.0), np.arange(0.0, 2.5, step)])
    for local_map, _ in paper_walk(line_y, xs, noise=0.01):
        worst = max(worst, len(local_map.moved_in_points((1.0, 0.0), 3.0, config.moved_in_scans,
                                                         config.moving_apart_m)))
    assert worst < config.yield_min_points


@pytest.mark.parametrize('speed', [0.25, 0.35])
def test_a_body_walking_straight_at_the_laser_is_moving_over_its_front(speed):
    """Patrol's cylinder and box walked head-on at a robot, slower than 1.5 cells a scan: behind each new
    front return (along the beam) lay the last scan's front, occupied, so the front counted as the room
    (traced at 88754e9: the robot planned round it and walked on beside it, 0.04-0.11 m from its surface).
    Every front return the scan hits must be moving once the body has walked into seen free space."""
    from nao_foql_planner.obstacle_monitor import MonitorConfig
    config = MonitorConfig()
    local_map = LocalMap()
    for _ in range(40):
        scan(local_map, np.full(BEAMS, np.inf))          # the floor seen free, nothing else within range
    not_moving = []
    for step in range(40):                               # a 0.25 m-radius body from 2.2 m toward the laser
        centre = np.array([2.2 - 0.1 * speed * step, 0.0])
        scan(local_map, pole_ranges((0.0, 0.0), centre, 0.25))
        surface = local_map.occupied_points((0.0, 0.0), 3.0)
        surface = surface[local_map.hit_by_latest_scan(surface)]
        moved = local_map.moved_in_points((0.0, 0.0), 3.0, config.moved_in_scans, config.moving_apart_m)
        not_moving.append(len(surface) - len(moved[local_map.hit_by_latest_scan(moved)]))
    assert max(not_moving[1:]) == 0, not_moving
