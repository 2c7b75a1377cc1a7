"""Landmark hygiene: walls, corners and enclosures give no landmarks, the paper's objects do; existence counters.

Scans are ray-cast with the sim package's 2-D `Scenario.ray_ranges` (the
same geometry the scenario files describe), 667 beams over 240 degrees.
"""
import math

import numpy as np
import pytest

from nao_foql_sim.scenario import Obstacle, Pole, Pose2D, Scenario
from nao_fastslam.fastslam import FastSlam, FastSlamConfig
from nao_fastslam.models import expected_observations, landmark_from_observation
from nao_fastslam.scan_landmarks import ScanCoverage, ScanLandmarkConfig, extract_landmarks

INCREMENT = math.radians(0.36)
BEAMS = 667
ANGLE_MIN = -0.5 * (BEAMS - 1) * INCREMENT
RANGE_MIN, RANGE_MAX = 0.02, 5.6


def box(x, y, size_x, size_y, yaw=0.0):
    return Obstacle(shape='box', x=x, y=y, height=0.8, landmark=False, size=(size_x, size_y, 0.8), yaw=yaw)


def room(*obstacles, poles=()):
    return Scenario(name='test', start=Pose2D(0.0, 0.0), goal=(0.0, 0.0), obstacles=obstacles, landmarks=poles,
                    motion_noise_q=0.0)


def scan(scenario, pose, rng=None, noise=0.01):
    """Ranges seen from pose (x, y, yaw), with Gaussian range noise if rng is given."""
    ranges = scenario.ray_ranges(pose[:2], pose[2] + ANGLE_MIN + INCREMENT * np.arange(BEAMS), RANGE_MAX)
    return ranges if rng is None else ranges + noise * rng.standard_normal(BEAMS)


def extract(ranges):
    return extract_landmarks(ranges, ANGLE_MIN, INCREMENT, RANGE_MIN, RANGE_MAX)


def views_around(scenario, distances, headings_off=(-1.0, 0.0, 1.0), count=48, beside=0.0):
    """Poses on circles round the origin, facing it (give or take headings_off), outside every obstacle.

    beside > 0 keeps only poses at least that far from the x axis.
    """
    for distance in distances:
        for angle in np.linspace(0.0, 2.0 * math.pi, count, endpoint=False):
            x, y = distance * math.cos(angle), distance * math.sin(angle)
            if scenario.clearance(np.array([[x, y]]))[0] < 0.15 or abs(y) < beside:
                continue
            for offset in headings_off:
                yield np.array([x, y, math.atan2(-y, -x) + offset])


CLOSED_ENCLOSURE = room(box(0.35, 0.0, 0.1, 0.8), box(-0.35, 0.0, 0.1, 0.8),
                        box(0.0, 0.35, 0.8, 0.1), box(0.0, -0.35, 0.8, 0.1))
LONG_WALL = room(box(0.0, 0.0, 3.0, 0.1))
# Two walls meeting at the origin, so long that their far ends are out of the laser's range.
CORNER = room(box(5.95, 0.0, 12.0, 0.1), box(0.0, 5.95, 0.1, 12.0))


@pytest.mark.parametrize('name, scenario, distances, beside', [
    ('an enclosure of four 0.8 x 0.1 m boxes', CLOSED_ENCLOSURE, (0.8, 1.5, 3.0), 0.0),
    # Beside the wall, at grazing angles too; end-on views are test_filter_walking_past_an_open_enclosure's.
    ('a 3 m wall', LONG_WALL, (0.3, 0.8, 2.0), 0.2),
    ('a wall corner, inside and outside', CORNER, (0.5, 1.5, 3.0), 0.0),
])
def test_walls_corners_and_enclosures_give_no_landmark(name, scenario, distances, beside):
    rng = np.random.default_rng(0)
    views = 0
    for pose in views_around(scenario, distances, beside=beside):
        for ranges in (scan(scenario, pose), scan(scenario, pose, rng)):
            observations = extract(ranges).observations
            assert len(observations) == 0, f'{name}: a landmark seen from {np.round(pose, 2)}'
            views += 1
    assert views > 200


@pytest.mark.parametrize('obstacle, pole, tolerance', [
    (Obstacle(shape='cylinder', x=0.0, y=0.0, height=0.8, landmark=True, radius=0.05), (), 0.03),
    (box(0.0, 0.0, 0.10, 0.18, yaw=0.3), (), 0.07),  # seen face-on, a box's depth is unknown: up to 6 cm off
    (None, (Pole(0.0, 0.0, 0.04),), 0.04),
])
def test_the_paper_objects_are_landmarks_from_every_side(obstacle, pole, tolerance):
    """The paper scenario's cylinder, box and pole, alone and in front of a wall 1.5 m behind them."""
    rng = np.random.default_rng(1)
    for background in ((), (box(-1.6, 0.0, 0.1, 6.0),)):
        scenario = room(*(((obstacle,) if obstacle else ()) + background), poles=pole)
        for pose in views_around(scenario, (0.35, 1.0, 2.5), headings_off=(-1.2, 0.3), count=24):
            if background and pose[0] < -1.2:
                continue  # behind the wall
            observations = extract(scan(scenario, pose, rng)).observations
            assert len(observations) == 1, f'seen from {np.round(pose, 2)}'
            centre, _ = landmark_from_observation(pose, observations[0])
            assert np.hypot(*centre) < tolerance


# The boxes of the paper scenario and of long_course: (size, yaw).
BOXES = [((0.10, 0.18), 0.0), ((0.14, 0.16), 0.2), ((0.12, 0.18), -0.3)]


def off_every_face_normal(pose, yaw):
    """Angle between the line of sight from pose to the origin and the nearest normal of a box turned by yaw."""
    return abs(math.remainder(math.atan2(pose[1], pose[0]) - yaw, 0.5 * math.pi))


@pytest.mark.parametrize('size, yaw', BOXES)
def test_a_box_seen_across_a_corner_is_observed_at_its_centre(size, yaw):
    """Two faces in view: the midpoint of their far ends. Taken as a circle, 2.1-2.9 cm off (median), 3.5-5.2 (p95)."""
    scenario = room(box(0.0, 0.0, *size, yaw=yaw))
    rng = np.random.default_rng(2)
    errors = []
    for pose in views_around(scenario, (0.4, 0.8, 1.5), headings_off=(-0.6, 0.0, 0.6), count=72):
        if off_every_face_normal(pose, yaw) >= math.radians(20.0):
            observations = extract(scan(scenario, pose, rng)).observations
            assert len(observations) == 1
            errors.append(np.hypot(*landmark_from_observation(pose, observations[0])[0]))
    assert len(errors) >= 350
    assert np.median(errors) < 0.01 and np.percentile(errors, 95) < 0.0225  # the far ends unprojected: 0.0245


@pytest.mark.parametrize('radius', [0.04, 0.05, 0.07, 0.1])
def test_a_round_landmark_is_seldom_taken_for_a_box_corner(radius):
    """With 1 cm range noise a few views of a small cylinder fit two lines well: 1.5-5 cm off, not within 1.5 cm.

    Measured: 4.6 / 4.6 / 3.2 / 1.5 % of the views (the circle rule alone: 4.2 / 2.4 / 1.2 / 1.4 %; without the
    faces' least length, 5.6 % for the 0.04 m pole).
    """
    scenario = room(Obstacle(shape='cylinder', x=0.0, y=0.0, height=0.8, landmark=True, radius=radius))
    rng = np.random.default_rng(3)
    errors = []
    for pose in views_around(scenario, (0.4, 0.8, 1.5, 2.5), headings_off=(-0.6, 0.0, 0.6), count=72):
        observations = extract(scan(scenario, pose, rng)).observations
        errors.append(np.hypot(*landmark_from_observation(pose, observations[0])[0]))
    assert len(errors) == 864
    assert np.mean(np.array(errors) > 0.015) <= 0.05 and max(errors) < 0.05


def test_a_box_seen_face_on_gets_the_wider_range_noise_and_a_pole_or_a_corner_does_not():
    """One face says nothing of the depth behind it: the centre's range is uncertain by about the box's size."""
    config = ScanLandmarkConfig()
    face = room(box(0.0, 0.0, 0.10, 0.18))
    rng = np.random.default_rng(5)
    for distance in (0.4, 0.8, 1.2, 2.0):
        pose = np.array([distance, 0.0, math.pi])
        assert extract(scan(face, pose)).covariances[0][0, 0] == config.face_range_std ** 2
        wide = [extract(scan(face, pose, rng)).covariances[0][0, 0] == config.face_range_std ** 2 for _ in range(20)]
        assert sum(wide) >= 18, f'the 0.18 m face seen from {distance} m'
        assert extract(scan(face, np.array([distance, distance, -0.75 * math.pi]))).covariances[0][0, 0] == (
            config.range_std ** 2), 'across the corner'
        pole = room(poles=(Pole(0.0, 0.0, 0.04),))
        assert extract(scan(pole, pose)).covariances[0][0, 0] == config.range_std ** 2


def test_filter_walking_past_an_open_enclosure_keeps_only_the_real_poles():
    """Four 0.8 x 0.1 m walls with gaps at the corners, approached along one wall's line.

    Seen exactly end-on, a wall's 0.1 m end face looks like a small box and
    becomes a landmark; seen from anywhere else it is part of a long cluster,
    the landmark is in view but not observed, and its existence counter
    removes it. The two poles stay.
    """
    enclosure = room(box(1.5, 0.0, 0.1, 0.8), box(2.5, 0.0, 0.1, 0.8), box(2.0, 0.5, 0.8, 0.1),
                     box(2.0, -0.5, 0.8, 0.1), poles=(Pole(0.8, -1.0, 0.04), Pole(3.2, 1.2, 0.04)))
    start = np.array([0.0, 0.5])
    path = ([(x, 0.5, 0.0) for x in np.arange(0.0, 1.0, 0.01)]
            + [(1.0, y, 0.0) for y in np.arange(0.5, 1.0, 0.01)]
            + [(x, 1.0, 0.0) for x in np.arange(1.0, 3.0, 0.01)]
            + [(3.0, 1.0, yaw) for yaw in np.arange(0.0, -2.5, -0.02)])
    rng = np.random.default_rng(2)
    slam = FastSlam(FastSlamConfig(q=0.0))
    previous = None
    created = set()
    for pose in np.array(path):
        if previous is not None:
            slam.predict_from_odom(previous, pose)
        previous = pose
        assert slam.update(*extract(scan(enclosure, pose, rng)))
        created |= {landmark.id for landmark in slam.landmarks()}
    poles = np.array([[0.8, -1.0], [3.2, 1.2]]) - start  # the map frame starts at the first pose
    mapped = np.array([landmark.position for landmark in slam.landmarks()])
    assert len(created) > len(poles), 'the end faces should have been mapped for a while'
    assert len(mapped) == 2
    assert np.all(np.linalg.norm(mapped[:, None] - poles[None], axis=-1).min(axis=1) < 0.03)


def coverage(reach):
    return ScanCoverage(ANGLE_MIN, INCREMENT, np.asarray(reach, dtype=float))


def landmark_seen(slam, position):
    """One observation [range, bearing] of a landmark at position from the filter's (single, fixed) pose."""
    return expected_observations(slam.particles()[0], np.asarray(position, dtype=float))[None, :]


def bearing_beams(bearing, half_width=0.12):
    """Beam indices within half_width [rad] of a bearing."""
    angles = ANGLE_MIN + INCREMENT * np.arange(BEAMS)
    return np.abs(angles - bearing) <= half_width


@pytest.fixture
def one_landmark():
    """A filter (one particle, no motion noise) that has seen a landmark 1.5 m ahead once: evidence 1."""
    slam = FastSlam(FastSlamConfig(particles=1, q=0.0, max_evidence=3))
    slam.update(landmark_seen(slam, (1.5, 0.0)))
    return slam


def evidence(slam):
    return [landmark.evidence for landmark in slam.landmarks(include_provisional=True)]


def test_existence_counter_rises_when_seen_and_is_capped(one_landmark):
    for expected in (2, 3, 3):
        one_landmark.update(landmark_seen(one_landmark, (1.5, 0.0)))
        assert evidence(one_landmark) == [expected]


def test_a_landmark_in_view_but_not_seen_loses_evidence_and_goes_below_zero(one_landmark):
    free = coverage(np.full(BEAMS, 3.0))  # a wall 3 m away behind where the landmark was: it is gone
    for _ in range(2):
        one_landmark.update(landmark_seen(one_landmark, (1.5, 0.0)))
    assert evidence(one_landmark) == [3]
    for expected in (2, 1, 0):
        one_landmark.update(np.zeros((0, 2)), None, free)
        assert evidence(one_landmark) == [expected]
    one_landmark.update(np.zeros((0, 2)), None, free)
    assert evidence(one_landmark) == [], 'tau < 0: removed (max_evidence + 1 = 4 misses after the cap)'


def test_without_coverage_the_field_of_view_and_range_decide(one_landmark):
    one_landmark.update(np.zeros((0, 2)))
    assert evidence(one_landmark) == [0]
    behind = FastSlam(FastSlamConfig(particles=1, q=0.0))
    behind.update(landmark_seen(behind, (1.5, 0.0)))
    behind.predict([0.0, 0.0, math.pi])  # the landmark is now behind the 240 degree field of view
    behind.update(np.zeros((0, 2)))
    assert evidence(behind) == [1]


@pytest.mark.parametrize('what, reach', [
    ('hidden behind something nearer', 1.5 - 0.3 - 0.01),
    ('under unknown beams (NaN, 0.0)', 0.0),
])
def test_a_landmark_the_laser_could_not_see_keeps_its_evidence(one_landmark, what, reach):
    ranges = np.full(BEAMS, 3.0)
    ranges[bearing_beams(0.0, half_width=0.11)] = reach
    one_landmark.update(np.zeros((0, 2)), None, coverage(ranges))
    assert evidence(one_landmark) == [1], what


def test_the_landmark_counts_as_seen_up_to_the_visibility_margin(one_landmark):
    """Beams that reach to visibility_margin_m (0.3 m) short of the landmark's centre saw where it should be."""
    ranges = np.full(BEAMS, 3.0)
    ranges[bearing_beams(0.0)] = 1.5 - 0.3 + 1e-9
    one_landmark.update(np.zeros((0, 2)), None, coverage(ranges))
    assert evidence(one_landmark) == [0]


def test_a_blind_scan_changes_nothing(one_landmark):
    before = [(lm.id, lm.position.tolist(), lm.observations, lm.evidence)
              for lm in one_landmark.landmarks(include_provisional=True)]
    for value in (0.0, math.nan, math.inf):
        observations = extract(np.full(BEAMS, value))
        assert one_landmark.update(*observations) is True
    after = [(lm.id, lm.position.tolist(), lm.observations, lm.evidence)
             for lm in one_landmark.landmarks(include_provisional=True)]
    assert after == before


def test_occlusion_in_the_paper_scenario_does_not_prune_the_box():
    """From the start, the cylinder hides the box for a while: no evidence is lost meanwhile."""
    scenario = room(Obstacle(shape='cylinder', x=0.595, y=-0.01, height=0.8, landmark=True, radius=0.05),
                    box(1.17, -0.29, 0.10, 0.18))
    slam = FastSlam(FastSlamConfig(particles=1, q=0.0))
    assert slam.update(*extract(scan(scenario, np.zeros(3))))
    assert len(slam.landmarks(include_provisional=True)) == 2
    hidden = np.array([0.02, 0.27, 0.0])  # on the line from the box through the cylinder
    slam.predict_from_odom(np.zeros(3), hidden)
    observations = extract(scan(scenario, hidden))
    assert len(observations.observations) == 1, 'only the cylinder is seen'
    slam.update(*observations)
    assert sorted(evidence(slam)) == [1, 2]


def test_a_landmark_nearer_than_the_visibility_margin_is_not_missed_under_unknown_beams():
    """0.25 m ahead, closer than visibility_margin_m (0.3 m): unknown beams (reach 0) still say nothing."""
    slam = FastSlam(FastSlamConfig(particles=1, q=0.0))
    slam.update(landmark_seen(slam, (0.25, 0.0)))
    ranges = np.full(BEAMS, 3.0)
    ranges[bearing_beams(0.0)] = 0.0
    slam.update(np.zeros((0, 2)), None, coverage(ranges))
    assert evidence(slam) == [1]
