"""Landmark extraction from LaserScan arrays: clustering, rejection rules, inf/NaN and centre accuracy."""
import math

import numpy as np
import pytest

from nao_fastslam.models import landmark_from_observation
from nao_fastslam.scan_landmarks import ScanLandmarkConfig, extract_landmarks
from nao_fastslam.synthetic import SyntheticWorld, simulate_scan

INCREMENT = math.radians(0.36)
ANGLE_MIN = -math.radians(120.0)
BEAMS = 667


def scan_with(clusters, background=math.inf):
    """Ranges of a scan with {first_beam: ranges} clusters on a background value."""
    ranges = np.full(BEAMS, background)
    for first, values in clusters.items():
        ranges[first:first + len(values)] = values
    return ranges


def extract(ranges, config=ScanLandmarkConfig(landmark_radius_m=0.05)):
    return extract_landmarks(ranges, ANGLE_MIN, INCREMENT, 0.02, 5.6, config)


def test_one_pole_gives_its_centre_behind_the_surface():
    observations, covariances, _ = extract(scan_with({300: [1.0] * 5}))
    assert observations.shape == (1, 2) and covariances.shape == (1, 2, 2)
    assert observations[0, 0] == pytest.approx(1.05)
    assert observations[0, 1] == pytest.approx(ANGLE_MIN + 302 * INCREMENT)
    np.testing.assert_allclose(covariances[0], np.diag([0.03 ** 2, 0.01 ** 2]))


def test_beams_are_returns_no_returns_or_unknown_after_rep_117():
    """Coverage reach: the range of a return, range_max for no return, 0 for unknown; the limits are returns."""
    values = [0.02, 0.0199, 5.6, 5.6001, math.inf, -math.inf, math.nan, 0.0, -1.0, 2.0]
    ranges = scan_with({300: values}, background=3.0)
    reach = extract(ranges).coverage.reach[300:300 + len(values)]
    np.testing.assert_array_equal(reach, [0.02, 0.0, 5.6, 5.6, 5.6, 0.0, 0.0, 0.0, 0.0, 2.0])


@pytest.mark.parametrize('neighbour, kept', [
    (math.inf, True), (5.7, True), (3.0, True),  # no return within range, or a background farther away
    (math.nan, False), (-math.inf, False), (0.0, False), (0.01, False),  # unknown: the extent cannot be judged
    (0.5, False),  # nearer: partly hidden
])
def test_a_cluster_is_judged_by_the_beams_just_beyond_it(neighbour, kept):
    for side in (299, 305):
        ranges = scan_with({300: [1.0] * 5})
        ranges[side] = neighbour
        assert len(extract(ranges).observations) == int(kept), f'neighbour {neighbour} at beam {side}'


@pytest.mark.parametrize('value', [0.0, math.nan, math.inf, -math.inf])
def test_a_uniform_scan_gives_no_observation_and_covers_nothing(value):
    observations, covariances, coverage = extract(np.full(BEAMS, value))
    assert observations.shape == (0, 2) and covariances.shape == (0, 2, 2)
    assert not np.any(coverage.reach), 'a scan without a single return cannot tell an empty room from a blind laser'


def test_range_jumps_split_clusters():
    observations, _, _ = extract(scan_with({300: [2.0] * 5 + [1.5] * 5}))
    assert len(observations) == 1, 'the far half is partly hidden by the near half and is dropped'
    assert observations[0, 0] == pytest.approx(1.55)


def test_walls_and_single_beams_are_not_landmarks():
    wall = scan_with({100: np.full(120, 1.0)})
    assert len(extract(wall).observations) == 0
    single = scan_with({300: [1.0]})
    assert len(extract(single).observations) == 0


def test_clusters_cut_by_the_field_of_view_are_rejected():
    ranges = scan_with({0: [1.0] * 4, BEAMS - 4: [1.0] * 4})
    assert len(extract(ranges).observations) == 0


def test_pole_in_front_of_a_wall_is_kept_and_pole_behind_an_edge_is_not():
    in_front = scan_with({300: [1.0] * 5}, background=3.0)
    assert len(extract(in_front).observations) == 1
    behind_edge = scan_with({300: [2.0] * 5, 305: [1.0] * 200})
    assert len(extract(behind_edge).observations) == 0
    behind_something_too_close = scan_with({300: [2.0] * 5, 305: [-math.inf] * 3})
    assert len(extract(behind_something_too_close).observations) == 0


@pytest.mark.parametrize('after, kept', [(1.375, False), (1.3749, True), (1.25, True), (math.inf, True)])
def test_a_surface_that_keeps_receding_beyond_the_jump_is_a_wall_not_a_background(after, kept):
    """Beyond a jump of 0.25 m, a next beam farther again by half of it (0.125 m, exactly): wall at a grazing angle."""
    ranges = scan_with({300: [1.0] * 5, 305: [1.25, after]}, background=3.0)
    assert len(extract(ranges).observations) == int(kept)


def test_a_wall_broken_up_by_range_jumps_at_a_grazing_angle_gives_no_landmark():
    """A 0.1 m end face, then the wall's side receding at a grazing angle in steps larger than the jump threshold."""
    ranges = scan_with({300: [1.0] * 5, 305: 1.0 + 0.15 * np.arange(1, 20)})
    assert len(extract(ranges).observations) == 0


def wedge(depth_per_rad, half_angle=0.05, apex_range=1.0):
    """A cluster nearest in its middle, receding linearly in bearing toward both ends: a wedge pointing at the laser."""
    beams = int(round(half_angle / INCREMENT))
    offsets = np.arange(-beams, beams + 1) * INCREMENT
    return scan_with({300: apex_range + depth_per_rad * np.abs(offsets)})


def test_a_cluster_long_in_depth_is_not_compact_even_with_close_end_points():
    config = ScanLandmarkConfig(landmark_radius_m=0.05)
    ranges = wedge(depth_per_rad=8.0)  # ends 0.4 m behind the apex, 0.1 m apart
    first, last = np.flatnonzero(np.isfinite(ranges))[[0, -1]]
    angles = ANGLE_MIN + INCREMENT * np.array([first, last])
    chord = math.dist(*[(ranges[b] * math.cos(a), ranges[b] * math.sin(a)) for b, a in zip((first, last), angles)])
    assert chord < config.max_width_m, 'the end points alone would pass for a pole'
    assert len(extract(ranges, config).observations) == 0
    assert len(extract(wedge(depth_per_rad=2.0), config).observations) == 1, 'the same wedge, 0.1 m deep, is compact'


def corner_scan(depth):
    """41 beams at 1 m whose middle lies `depth` farther (> 0: an inside corner) or nearer, linearly from the ends."""
    offsets = np.abs(np.arange(-20, 21)) / 20  # 1 at the ends, 0 in the middle
    return scan_with({300: 1.0 + depth * (1.0 - offsets)})


@pytest.mark.parametrize('depth, kept', [(0.15, False), (0.0, True), (-0.15, True)])
def test_an_inside_corner_is_not_a_pole(depth, kept):
    assert len(extract(corner_scan(depth)).observations) == int(kept)


@pytest.mark.parametrize('offset, kept', [(0.0501, False), (0.0499, True)])
def test_concavity_limit_is_the_middle_third_behind_the_chord(offset, kept):
    """The middle third of 41 beams on a line parallel to the end points' chord, offset behind it (limit 0.05 m)."""
    beams = np.arange(300, 341)
    angles = ANGLE_MIN + INCREMENT * beams
    ends = np.array([[math.cos(angles[0]), math.sin(angles[0])], [math.cos(angles[-1]), math.sin(angles[-1])]])
    normal = np.array([ends[1, 1] - ends[0, 1], ends[0, 0] - ends[1, 0]])
    normal /= np.linalg.norm(normal)
    normal *= np.sign(normal @ ends[0])  # away from the laser
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    depth = np.where((beams >= 313) & (beams <= 327), offset, 0.0)  # the middle third: beams 13..27 of 0..40
    ranges = (ends[0] @ normal + depth) / (directions @ normal)  # on the chord, or `offset` behind it
    assert len(extract(scan_with({300: ranges})).observations) == int(kept)


def test_reversed_scan_direction_is_handled():
    ranges = scan_with({300: [1.0] * 5})
    forward = extract_landmarks(ranges, ANGLE_MIN, INCREMENT, 0.02, 5.6).observations
    last_angle = ANGLE_MIN + (BEAMS - 1) * INCREMENT
    backward = extract_landmarks(ranges[::-1], last_angle, -INCREMENT, 0.02, 5.6).observations
    np.testing.assert_allclose(backward, forward)


@pytest.mark.parametrize('radius', [0.04, 0.1, 0.15])
@pytest.mark.parametrize('distance', [0.5, 1.5, 4.0])
def test_estimated_radius_puts_the_centre_within_a_centimetre(radius, distance):
    world = SyntheticWorld(landmarks=((distance * math.cos(0.3), distance * math.sin(0.3)),), landmark_radii=(radius,),
                           range_std=0.0)
    ranges = simulate_scan(world, np.zeros(3), np.random.default_rng(0))
    increment = world.fov / (world.beam_count - 1)
    observations = extract_landmarks(ranges, -0.5 * world.fov, increment, 0.02, 5.6).observations
    centre, _ = landmark_from_observation(np.zeros(3), observations[0])
    assert np.linalg.norm(centre - world.landmarks[0]) < 0.01


def test_stated_covariance_covers_the_centre_error_of_noisy_scans():
    rng = np.random.default_rng(4)
    squared_distances = []
    for _ in range(300):
        distance, bearing, radius = rng.uniform(0.4, 4.5), rng.uniform(-1.8, 1.8), rng.uniform(0.04, 0.15)
        world = SyntheticWorld(landmarks=((distance * math.cos(bearing), distance * math.sin(bearing)),),
                               landmark_radii=(radius,), range_std=0.02)
        ranges = simulate_scan(world, np.zeros(3), rng)
        observations, covariances, _ = extract_landmarks(ranges, -0.5 * world.fov,
                                                         world.fov / (world.beam_count - 1), 0.02, 5.6)
        assert len(observations) == 1
        error = observations[0] - [distance, bearing]
        squared_distances.append(error @ np.linalg.solve(covariances[0], error))
    assert np.mean(np.array(squared_distances) < 5.99) > 0.9, '95 % ellipse should hold at least 90 % of centres'


@pytest.mark.parametrize('field, value', [
    ('jump_threshold_m', 0.0), ('min_beams', 0), ('min_width_m', -0.1), ('min_width_m', 1.0),
    ('max_width_m', math.inf), ('max_concavity_m', 0.0), ('landmark_radius_m', -0.01), ('range_std', 0.0),
    ('bearing_std', math.nan),
])
def test_config_rejects_bad_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ScanLandmarkConfig(**{field: value})


def test_bad_scan_arguments_raise_value_error():
    with pytest.raises(ValueError, match='ranges'):
        extract_landmarks(np.ones((2, 3)), ANGLE_MIN, INCREMENT, 0.02, 5.6)
    with pytest.raises(ValueError, match='angle_increment'):
        extract_landmarks(np.ones(5), ANGLE_MIN, 0.0, 0.02, 5.6)
    with pytest.raises(ValueError, match='range_max'):
        extract_landmarks(np.ones(5), ANGLE_MIN, INCREMENT, 1.0, 0.5)
