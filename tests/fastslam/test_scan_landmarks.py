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
    observations, covariances = extract(scan_with({300: [1.0] * 5}))
    assert observations.shape == (1, 2) and covariances.shape == (1, 2, 2)
    assert observations[0, 0] == pytest.approx(1.05)
    assert observations[0, 1] == pytest.approx(ANGLE_MIN + 302 * INCREMENT)
    np.testing.assert_allclose(covariances[0], np.diag([0.03 ** 2, 0.01 ** 2]))


def test_inf_nan_and_out_of_range_beams_carry_no_return():
    ranges = scan_with({100: [1.0] * 4, 200: [2.0] * 5, 400: [0.01, 0.01], 500: [6.0] * 6})
    ranges[:50] = math.nan
    ranges[199] = math.nan
    ranges[205] = math.nan
    observations, _ = extract(ranges)
    bearings = ANGLE_MIN + INCREMENT * np.array([101.5, 202.0])
    np.testing.assert_allclose(observations[:, 1], bearings)
    np.testing.assert_allclose(observations[:, 0], [1.05, 2.05])


def test_an_all_empty_scan_gives_no_observation():
    observations, covariances = extract(np.full(BEAMS, math.inf))
    assert observations.shape == (0, 2) and covariances.shape == (0, 2, 2)


def test_range_jumps_split_clusters():
    observations, _ = extract(scan_with({300: [2.0] * 5 + [1.5] * 5}))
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
    observations, _ = extract_landmarks(ranges, -0.5 * world.fov, world.fov / (world.beam_count - 1), 0.02, 5.6)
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
        observations, covariances = extract_landmarks(ranges, -0.5 * world.fov, world.fov / (world.beam_count - 1),
                                                      0.02, 5.6)
        assert len(observations) == 1
        error = observations[0] - [distance, bearing]
        squared_distances.append(error @ np.linalg.solve(covariances[0], error))
    assert np.mean(np.array(squared_distances) < 5.99) > 0.9, '95 % ellipse should hold at least 90 % of centres'


@pytest.mark.parametrize('field, value', [
    ('jump_threshold_m', 0.0), ('min_beams', 0), ('min_width_m', -0.1), ('min_width_m', 1.0),
    ('max_width_m', math.inf), ('landmark_radius_m', -0.01), ('range_std', 0.0), ('bearing_std', math.nan),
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
