"""The stop zone at its thresholds: reach (<=), direction (> 0), min_points, braking margin, REP 117 beams."""
import math

import numpy as np
import pytest

from nao_safety.stop_zone import (CLEAR, OBSTACLE, SCAN_BLIND, Decision, ScanInBase, StopZoneConfig, combine,
                                  decide, scan_in_base)

CONFIG = StopZoneConfig()   # the shipped defaults: 0.22 m, 0.3 s, 3 points, 0.5
BEAMS = 667
ANGLE_MIN = -math.radians(120.0)
ANGLE_INCREMENT = math.radians(240.0) / (BEAMS - 1)
RANGE_MIN, RANGE_MAX = 0.02, 5.6
WALK = 0.16   # NAO's top forward speed [m/s]


def laser_directions():
    bearings = ANGLE_MIN + ANGLE_INCREMENT * np.arange(BEAMS)
    return np.column_stack([np.cos(bearings), np.sin(bearings)])


def returns(*points):
    """A scan whose every beam is valid, holding exactly these base_link returns."""
    return ScanInBase(directions=laser_directions(), points=np.array(points, dtype=float).reshape(-1, 2),
                      valid=np.ones(BEAMS, dtype=bool))


def cluster(x, y, count=CONFIG.min_points):
    return returns(*[(x, y)] * count)


def test_a_return_exactly_at_the_reach_is_inside_and_one_cm_beyond_is_outside():
    reach = CONFIG.reach(WALK)
    at_reach = decide(WALK, 0.0, cluster(reach, 0.0), CONFIG)
    assert at_reach == Decision(stopped=True, reason=OBSTACLE, closest_m=reach, points_in_zone=3,
                                zone_length_m=reach, valid_fraction=1.0)
    beyond = decide(WALK, 0.0, cluster(reach + 0.01, 0.0), CONFIG)
    assert not beyond.stopped and beyond.reason == CLEAR and beyond.points_in_zone == 0
    assert beyond.closest_m == math.inf


def test_the_reach_is_stop_distance_plus_the_braking_margin():
    assert CONFIG.reach(WALK) == pytest.approx(0.22 + 0.16 * 0.3)
    sideways = decide(0.0, 0.06, cluster(0.0, 0.05), CONFIG)
    assert sideways.zone_length_m == pytest.approx(0.22 + 0.06 * 0.3)
    diagonal = decide(0.16, -0.06, cluster(0.1, 0.0), CONFIG)
    assert diagonal.zone_length_m == pytest.approx(0.22 + math.hypot(0.16, 0.06) * 0.3)


def test_the_braking_margin_grows_with_speed():
    """A return 0.25 m ahead: inside the reach at walking speed, outside when creeping."""
    obstacle = cluster(0.25, 0.0)
    assert not decide(0.02, 0.0, obstacle, CONFIG).stopped   # reach 0.226
    assert decide(WALK, 0.0, obstacle, CONFIG).stopped        # reach 0.268
    lengths = [decide(v, 0.0, obstacle, CONFIG).zone_length_m for v in (0.01, 0.05, 0.1, 0.16)]
    assert lengths == sorted(lengths) and lengths[0] < lengths[-1]


def test_one_return_short_of_min_points_does_not_stop():
    short = decide(WALK, 0.0, cluster(0.2, 0.0, count=CONFIG.min_points - 1), CONFIG)
    assert not short.stopped and short.reason == CLEAR
    assert short.points_in_zone == CONFIG.min_points - 1 and short.closest_m == pytest.approx(0.2)
    assert decide(WALK, 0.0, cluster(0.2, 0.0, count=CONFIG.min_points), CONFIG).stopped


def test_a_return_exactly_perpendicular_to_the_motion_does_not_count():
    assert decide(WALK, 0.0, cluster(0.0, 0.1), CONFIG).points_in_zone == 0
    assert decide(0.1, 0.1, cluster(0.1, -0.1), CONFIG).points_in_zone == 0   # p . v == 0 exactly
    assert decide(WALK, 0.0, cluster(1e-3, 0.1), CONFIG).stopped                # the least step ahead counts


def test_moving_away_from_a_return_passes_and_moving_toward_it_stops():
    ahead = cluster(0.18, 0.0)
    assert decide(WALK, 0.0, ahead, CONFIG).stopped
    assert not decide(-0.08, 0.0, ahead, CONFIG).stopped
    left = cluster(0.0, 0.18)
    assert decide(0.0, 0.06, left, CONFIG).stopped
    assert not decide(0.0, -0.06, left, CONFIG).stopped


def test_standing_or_turning_in_place_has_no_zone():
    touching = cluster(0.05, 0.0, count=50)
    standing = decide(0.0, 0.0, touching, CONFIG)
    assert standing == Decision(stopped=False, reason=CLEAR)
    assert standing.zone_length_m == 0.0


def scan_with_valid(valid):
    return ScanInBase(directions=laser_directions(), points=np.empty((0, 2)), valid=valid)


def test_blind_below_min_valid_fraction_of_the_beams_along_the_motion():
    along = np.flatnonzero(laser_directions() @ np.array([1.0, 0.0]) > 0.0)
    config = StopZoneConfig(min_valid_fraction=250 / along.size)
    valid = np.zeros(BEAMS, dtype=bool)
    valid[along[:250]] = True
    at_threshold = decide(WALK, 0.0, scan_with_valid(valid), config)
    assert not at_threshold.stopped and at_threshold.valid_fraction == config.min_valid_fraction
    valid[along[249]] = False
    blind = decide(WALK, 0.0, scan_with_valid(valid), config)
    assert blind.stopped and blind.reason == SCAN_BLIND and blind.valid_fraction < config.min_valid_fraction
    assert blind.zone_length_m == config.reach(WALK)


def test_invalid_beams_behind_the_motion_do_not_blind_it():
    behind = laser_directions() @ np.array([1.0, 0.0]) <= 0.0
    assert not decide(WALK, 0.0, scan_with_valid(~behind), CONFIG).stopped
    assert decide(-0.08, 0.0, scan_with_valid(~behind), CONFIG).reason == SCAN_BLIND


def test_min_valid_fraction_zero_never_blinds():
    config = StopZoneConfig(min_valid_fraction=0.0)
    assert not decide(WALK, 0.0, scan_with_valid(np.zeros(BEAMS, dtype=bool)), config).stopped


def test_rep117_beams_nan_minus_inf_and_out_of_limits_are_invalid_plus_inf_is_free():
    ranges = [math.nan, -math.inf, 0.0, 0.019, RANGE_MIN, 1.0, RANGE_MAX, 5.61, math.inf]
    scan = scan_in_base(ranges, 0.0, 0.01, RANGE_MIN, RANGE_MAX, CONFIG)
    assert scan.valid.tolist() == [False, False, False, False, True, True, True, False, True]
    np.testing.assert_allclose(np.hypot(*scan.points.T), [RANGE_MIN, 1.0, RANGE_MAX])


def test_all_nan_scan_is_blind():
    scan = scan_in_base([math.nan] * BEAMS, ANGLE_MIN, ANGLE_INCREMENT, RANGE_MIN, RANGE_MAX, CONFIG)
    decision = decide(WALK, 0.0, scan, CONFIG)
    assert decision.stopped and decision.reason == SCAN_BLIND and decision.valid_fraction == 0.0


def test_all_plus_inf_scan_is_clear():
    scan = scan_in_base([math.inf] * BEAMS, ANGLE_MIN, ANGLE_INCREMENT, RANGE_MIN, RANGE_MAX, CONFIG)
    assert decide(WALK, 0.0, scan, CONFIG) == Decision(stopped=False, reason=CLEAR, zone_length_m=CONFIG.reach(WALK))


def test_laser_offsets_move_the_returns_into_base_link():
    config = StopZoneConfig(laser_x=0.1, laser_y=-0.05, laser_yaw=math.pi / 2)
    scan = scan_in_base([1.0], 0.0, 0.01, RANGE_MIN, RANGE_MAX, config)
    np.testing.assert_allclose(scan.points, [[0.1, 0.95]], atol=1e-12)
    np.testing.assert_allclose(scan.directions, [[0.0, 1.0]], atol=1e-12)


@pytest.mark.parametrize('geometry, message', [
    ((0.0, 0.0, RANGE_MIN, RANGE_MAX), 'angle_increment is 0'),
    ((math.nan, 0.01, RANGE_MIN, RANGE_MAX), 'angle_min'),
    ((0.0, 0.01, math.nan, RANGE_MAX), 'range_min'),
    ((0.0, 0.01, 1.0, 1.0), 'range limits'),
    ((0.0, 0.01, -0.1, RANGE_MAX), 'range limits'),
])
def test_unreadable_scan_geometry_is_refused(geometry, message):
    with pytest.raises(ValueError, match=message):
        scan_in_base([1.0], *geometry, CONFIG)
    with pytest.raises(ValueError, match='no ranges'):
        scan_in_base([], 0.0, 0.01, RANGE_MIN, RANGE_MAX, CONFIG)


def test_a_bogus_clear_scan_never_outvotes_an_occupied_one():
    occupied = decide(WALK, 0.0, cluster(0.2, 0.0), CONFIG)
    near = decide(WALK, 0.0, cluster(0.19, 0.0), CONFIG)
    clear = decide(WALK, 0.0, returns(), CONFIG)
    blind = decide(WALK, 0.0, scan_with_valid(np.zeros(BEAMS, dtype=bool)), CONFIG)
    assert combine([clear, occupied]) == occupied
    assert combine([occupied, clear]) == occupied
    assert combine([blind, occupied, near, clear]) == near
    assert combine([clear, blind]) == blind


@pytest.mark.parametrize('field, value, message', [
    ('stop_distance_m', 0.0, 'stop_distance_m must be > 0'),
    ('stop_distance_m', -1.0, 'stop_distance_m must be > 0'),
    ('stop_distance_m', math.inf, 'stop_distance_m must be a finite number'),
    ('reaction_time_s', -0.1, 'reaction_time_s must be >= 0'),
    ('reaction_time_s', math.nan, 'reaction_time_s must be a finite number'),
    ('min_points', 0, 'min_points must be >= 1'),
    ('min_points', 2.5, 'min_points must be an integer'),
    ('min_points', True, 'min_points must be an integer'),
    ('min_valid_fraction', 1.01, r'min_valid_fraction must lie in \[0, 1\]'),
    ('min_valid_fraction', -0.01, r'min_valid_fraction must lie in \[0, 1\]'),
    ('laser_x', math.nan, 'laser_x must be a finite number'),
    ('laser_yaw', 'north', 'laser_yaw must be a finite number'),
])
def test_config_refuses_bad_values_naming_them(field, value, message):
    with pytest.raises(ValueError, match=message):
        StopZoneConfig(**{field: value})


def test_config_accepts_the_edges():
    StopZoneConfig(reaction_time_s=0.0, min_points=1, min_valid_fraction=0.0)
    StopZoneConfig(min_valid_fraction=1.0)
