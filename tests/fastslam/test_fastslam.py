"""FastSlam filter: configuration, bad input, data association, pruning, resampling and estimates."""
import dataclasses
import math

import numpy as np
import pytest

from nao_fastslam.fastslam import FastSlam, FastSlamConfig
from nao_fastslam.geometry import wrap_angle
from nao_fastslam.models import expected_observations, pose_jacobian, predict_observations, sensor_poses

NOISE = np.diag([0.02 ** 2, 0.01 ** 2])


def observe(pose, landmarks, rng=None, laser_offset=(0.0, 0.0, 0.0)):
    """[range, bearing] (K, 2) of landmarks (K, 2) from a robot pose, noise-free unless rng is given."""
    z = expected_observations(sensor_poses(np.asarray(pose, dtype=float), laser_offset),
                              np.asarray(landmarks, dtype=float).T).T
    if rng is not None:
        z = z + rng.normal(size=z.shape) * np.sqrt(np.diag(NOISE))
    return z


def state(slam):
    """Everything observable about a filter, for comparing before and after a call."""
    landmarks = [(lm.id, lm.position.tolist(), lm.covariance.tolist(), lm.observations)
                 for lm in slam.landmarks(include_provisional=True)]
    return slam.particles().tolist(), slam.weights().tolist(), landmarks


@pytest.mark.parametrize('field, value', [
    ('particles', 0), ('particles', 2.5), ('particles', True), ('q', -0.01), ('q', math.nan),
    ('range_std', 0.0), ('bearing_std', -1.0), ('association_gate', 0.0), ('new_landmark_gate', 5.0),
    ('confirm_observations', 0), ('max_evidence', 0), ('resample_threshold', 1.5),
    ('resample_threshold', -0.1), ('laser_offset', (0.0, 0.0)), ('laser_offset', (0.0, math.inf, 0.0)),
    ('initial_pose', 'origin'), ('sensor_max_range', 0.0), ('sensor_fov', 7.0), ('visibility_margin_m', -0.1),
    ('initial_landmark_capacity', 0), ('seed', -1),
])
def test_config_rejects_out_of_range_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        FastSlamConfig(**{field: value})


def test_filter_needs_a_config():
    with pytest.raises(ValueError, match='config'):
        FastSlam({'particles': 10})


def test_non_finite_input_is_refused_and_leaves_the_state_unchanged():
    slam = FastSlam(FastSlamConfig(particles=20, seed=3))
    slam.update(observe([0, 0, 0], [[1.0, 0.5], [2.0, -0.5]]))
    slam.predict([0.05, 0.0, 0.02])
    before = state(slam)
    assert slam.predict([math.nan, 0.0, 0.0]) is False
    assert slam.predict_from_odom([0.0, 0.0, 0.0], [math.inf, 0.0, 0.0]) is False
    assert slam.update([[1.0, math.nan]]) is False
    assert slam.update([[1.0, 0.4]], [[[math.inf, 0.0], [0.0, 1e-4]]]) is False
    assert state(slam) == before


def test_malformed_input_raises_value_error_naming_the_argument():
    slam = FastSlam(FastSlamConfig(particles=5))
    with pytest.raises(ValueError, match='body_increment'):
        slam.predict([0.1, 0.0])
    with pytest.raises(ValueError, match='previous_pose'):
        slam.predict_from_odom([0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match='observations'):
        slam.update([1.0, 0.2])
    with pytest.raises(ValueError, match='observations'):
        slam.update([[-1.0, 0.2]])
    with pytest.raises(ValueError, match='covariances'):
        slam.update([[1.0, 0.2]], np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match='covariances'):
        slam.update([[1.0, 0.2]], [[[1e-4, 0.0], [0.0, -1e-4]]])
    with pytest.raises(ValueError, match='particle'):
        slam.landmarks(particle=5)


def test_empty_scan_changes_nothing():
    slam = FastSlam(FastSlamConfig(particles=10))
    slam.update(observe([0, 0, 0], [[1.0, 0.0]]))
    before = state(slam)
    assert slam.update(np.zeros((0, 2))) is True
    assert state(slam) == before


def test_reobserved_landmark_is_matched_not_duplicated():
    rng = np.random.default_rng(0)
    slam = FastSlam(FastSlamConfig(particles=50, seed=0))
    landmark = [1.2, 0.4]
    odom = np.zeros(3)
    for step in range(30):
        pose = odom.copy()
        assert slam.update(observe(pose, [landmark], rng), np.array([NOISE])) is True
        slam.predict([0.01, 0.0, 0.0])
        odom[0] += 0.01
    landmarks = slam.landmarks(include_provisional=True)
    assert len(landmarks) == 1
    assert landmarks[0].id == 0 and landmarks[0].observations == 30
    assert np.linalg.norm(landmarks[0].position - landmark) < 0.02


@pytest.mark.parametrize('together', [True, False])
def test_two_close_landmarks_are_kept_apart(together):
    rng = np.random.default_rng(1)
    slam = FastSlam(FastSlamConfig(particles=50, seed=1, confirm_observations=3))
    close_pair = np.array([[1.5, 0.0], [1.5, 0.15]])
    for step in range(20):
        seen = close_pair if together else close_pair[[step % 2]]
        slam.update(observe([0, 0, 0], seen, rng), np.tile(NOISE, (len(seen), 1, 1)))
    positions = np.array([lm.position for lm in slam.landmarks()])
    assert len(positions) == 2
    errors = np.linalg.norm(positions[np.argsort(positions[:, 1])] - close_pair, axis=1)
    assert np.all(errors < 0.03)


def test_laser_offset_places_landmarks_in_the_map_frame():
    offset = (0.08, -0.03, 0.3)
    slam = FastSlam(FastSlamConfig(particles=5, laser_offset=offset, initial_pose=(0.5, 0.2, 1.0)))
    landmark = [1.0, 1.5]
    slam.update(observe([0.5, 0.2, 1.0], [landmark], laser_offset=offset))
    np.testing.assert_allclose(slam.landmarks(include_provisional=True)[0].position, landmark, atol=1e-9)


def test_odometry_increment_is_applied_in_each_particle_frame():
    slam = FastSlam(FastSlamConfig(particles=3, q=0.0, initial_pose=(0.0, 0.0, np.pi / 2)))
    assert slam.predict_from_odom([2.0, 1.0, np.pi], [1.5, 1.0, np.pi + 0.1]) is True
    np.testing.assert_allclose(slam.particles(), np.tile([0.0, 0.5, np.pi / 2 + 0.1], (3, 1)), atol=1e-12)


def test_landmark_capacity_grows_beyond_the_initial_slots():
    slam = FastSlam(FastSlamConfig(particles=10, initial_landmark_capacity=1, confirm_observations=3))
    landmarks = np.array([[1.0, -1.0], [1.0, 0.0], [1.0, 1.0], [2.0, -1.0], [2.0, 1.0]])
    for _ in range(3):
        slam.update(observe([0, 0, 0], landmarks))
    estimated = np.array([lm.position for lm in slam.landmarks()])
    assert len(estimated) == 5
    np.testing.assert_allclose(estimated, landmarks, atol=1e-6)


def test_spurious_landmark_is_pruned_and_confirmed_one_kept():
    """Table 13.3: seen once (tau = 1), then missed twice while in view (tau = -1): removed."""
    slam = FastSlam(FastSlamConfig(particles=10))
    real, spurious = [1.0, 0.5], [2.0, -0.5]
    slam.update(observe([0, 0, 0], [real, spurious]))
    slam.update(observe([0, 0, 0], [real]))
    assert [lm.evidence for lm in slam.landmarks(include_provisional=True)] == [2, 0]
    slam.update(observe([0, 0, 0], [real]))
    kept = slam.landmarks(include_provisional=True)
    assert len(kept) == 1 and np.linalg.norm(kept[0].position - real) < 1e-6
    assert kept[0].observations == 3 and kept[0].evidence == 3


def one_particle_with(landmarks):
    """A filter with one particle and no motion noise that has seen landmarks [x, y] from the origin once."""
    slam = FastSlam(FastSlamConfig(particles=1, q=0.0))
    slam.update(observe([0, 0, 0], landmarks), np.tile(NOISE, (len(landmarks), 1, 1)))
    return slam


def association_distance(landmark, observation):
    """Squared Mahalanobis distance under S = H P H^T + R (one particle: no pose uncertainty to add)."""
    z, jacobian = predict_observations(np.zeros(3), landmark.position)
    innovation = np.asarray(observation, dtype=float) - z
    innovation[1] = wrap_angle(innovation[1])
    return innovation @ np.linalg.solve(jacobian @ landmark.covariance @ jacobian.T + NOISE, innovation)


def at_distance(landmark, squared_distance):
    """An observation straight behind the landmark (range only) at the given squared Mahalanobis distance."""
    z, _ = predict_observations(np.zeros(3), landmark.position)
    unit = association_distance(landmark, z + [1.0, 0.0])
    return z + [math.sqrt(squared_distance / unit), 0.0]


def observations_per_landmark(slam):
    return [lm.observations for lm in slam.landmarks(include_provisional=True)]


@pytest.mark.parametrize('nearer', [0, 1])
def test_an_observation_inside_the_gate_of_two_landmarks_takes_the_more_likely(nearer):
    slam = one_particle_with([[1.5, 0.0], [1.56, 0.0]])
    first, second = slam.landmarks(include_provisional=True)
    observation = [1.52, 0.0] if nearer == 0 else [1.54, 0.0]
    distances = [association_distance(first, observation), association_distance(second, observation)]
    assert max(distances) < slam.config.association_gate, 'both landmarks must be candidates'
    assert np.argmin(distances) == nearer
    slam.update([observation], [NOISE])
    expected = [1, 1]
    expected[nearer] = 2
    assert observations_per_landmark(slam) == expected


@pytest.mark.parametrize('fraction, matched', [(0.99, True), (1.01, False)])
def test_the_association_gate_decides_a_match(fraction, matched):
    """Just inside the gate: matched. Just outside (but inside the new-landmark gate): neither matched nor new."""
    slam = one_particle_with([[1.5, 0.0]])
    landmark = slam.landmarks(include_provisional=True)[0]
    observation = at_distance(landmark, fraction * slam.config.association_gate)
    assert association_distance(landmark, observation) == pytest.approx(fraction * slam.config.association_gate)
    assert 4.0 * slam.config.association_gate > slam.config.new_landmark_gate, 'a gate 4x as wide would match it'
    slam.update([observation], [NOISE])
    assert observations_per_landmark(slam) == ([2] if matched else [1]), 'and no new landmark either way'


@pytest.mark.parametrize('fraction, new', [(0.99, False), (1.01, True)])
def test_the_new_landmark_gate_decides_a_new_landmark(fraction, new):
    slam = one_particle_with([[1.5, 0.0]])
    landmark = slam.landmarks(include_provisional=True)[0]
    slam.update([at_distance(landmark, fraction * slam.config.new_landmark_gate)], [NOISE])
    assert observations_per_landmark(slam) == ([1, 1] if new else [1])


def test_two_observations_of_one_scan_never_take_the_same_landmark():
    """The first observation (behind the landmark) takes it; the second (as far in front) must not update it too."""
    slam = one_particle_with([[1.5, 0.0]])
    landmark = slam.landmarks(include_provisional=True)[0]
    behind = at_distance(landmark, 1.0)
    in_front = 2.0 * predict_observations(np.zeros(3), landmark.position)[0] - behind
    assert association_distance(landmark, in_front) == pytest.approx(1.0)
    slam.update([behind, in_front], [NOISE, NOISE])
    updated = slam.landmarks(include_provisional=True)
    assert len(updated) == 1, 'the second is too near for a new landmark'
    assert updated[0].observations == 2
    assert updated[0].position[0] > landmark.position[0] + 0.005, 'moved toward the first observation only'


def test_provisional_landmarks_are_hidden_unless_asked_for():
    slam = FastSlam(FastSlamConfig(particles=5, confirm_observations=3))
    for _ in range(2):
        slam.update(observe([0, 0, 0], [[1.0, 0.0]]))
    assert slam.landmarks() == []
    assert len(slam.landmarks(include_provisional=True)) == 1
    slam.update(observe([0, 0, 0], [[1.0, 0.0]]))
    assert len(slam.landmarks()) == 1


def test_resampled_copies_evolve_independently():
    rng = np.random.default_rng(5)
    # confirm_observations 1: every landmark weighs from its second sighting, so that the second update resamples
    slam = FastSlam(FastSlamConfig(particles=40, q=0.05, seed=5, confirm_observations=1))
    landmarks = [[1.0, 0.6], [1.4, -0.4]]
    slam.update(observe([0, 0, 0], landmarks, rng), np.tile(NOISE, (2, 1, 1)))
    for _ in range(3):
        slam.predict([0.1, 0.0, 0.0])
    slam.update(observe([0.3, 0, 0], landmarks, rng), np.tile(NOISE, (2, 1, 1)))
    assert slam.effective_sample_size() == pytest.approx(40.0), 'the update should have resampled'
    maps = [[lm.position.tolist() for lm in slam.landmarks(True, particle=i)] for i in range(40)]
    copies = [i for i in range(1, 40) if maps[i] == maps[0]]
    assert copies, 'resampling should have copied particle 0'
    slam.predict([0.1, 0.0, 0.0])
    slam.update(observe([0.4, 0, 0], [[1.0, -1.5]]))
    assert slam.effective_sample_size() == pytest.approx(40.0), 'a new landmark weighs all alike: no resampling'
    new_landmark = {i: slam.landmarks(True, particle=i)[-1].position for i in [0] + copies}
    for copy in copies:
        assert not np.array_equal(new_landmark[copy], new_landmark[0])
        assert [lm.position.tolist() for lm in slam.landmarks(True, particle=copy)][:2] == maps[0]


def test_heading_estimate_is_a_circular_mean_across_plus_minus_pi():
    slam = FastSlam(FastSlamConfig(particles=400, q=0.05, initial_pose=(0.0, 0.0, np.pi - 0.02), seed=2))
    slam.predict([0.0, 0.0, 0.04])
    headings = slam.particles()[:, 2]
    assert np.any(headings > 3.0) and np.any(headings < -3.0)
    mean, covariance = slam.estimate()
    assert abs(np.sin(mean[2] - (np.pi + 0.02))) < 0.01
    assert math.sqrt(covariance[2, 2]) < 0.05


def test_estimate_is_the_weighted_particle_mean():
    slam = FastSlam(FastSlamConfig(particles=200, q=0.05, seed=4))
    slam.predict([0.3, 0.0, 0.0])
    mean, covariance = slam.estimate()
    particles = slam.particles()
    np.testing.assert_allclose(mean[:2], particles[:, :2].mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(covariance[:2, :2], np.cov(particles[:, :2].T, bias=True), atol=1e-12)


def test_same_seed_same_run_and_reset_restarts_it():
    def run(slam):
        rng = np.random.default_rng(9)
        for step in range(15):
            slam.predict([0.02, 0.0, 0.01])
            slam.update(observe([0.02 * step, 0, 0.01 * step], [[1.0, 0.5], [1.5, -0.3]], rng))
        return state(slam)

    first = FastSlam(FastSlamConfig(particles=30, seed=11))
    result = run(first)
    assert run(FastSlam(FastSlamConfig(particles=30, seed=11))) == result
    assert run(FastSlam(FastSlamConfig(particles=30, seed=12))) != result
    first.reset()
    assert first.landmarks(include_provisional=True) == [] and np.all(first.particles() == 0.0)
    assert run(first) == result


def test_reset_to_a_pose():
    slam = FastSlam(FastSlamConfig(particles=4))
    slam.reset(pose=(1.0, 2.0, 3.0))
    np.testing.assert_allclose(slam.particles(), np.tile([1.0, 2.0, 3.0], (4, 1)))
    with pytest.raises(ValueError, match='pose'):
        slam.reset(pose=(1.0, math.nan, 0.0))


def test_config_fields_map_to_ros_parameters():
    names = [field.name for field in dataclasses.fields(FastSlamConfig)]
    assert 'particles' in names and 'laser_offset' in names and len(names) == len(set(names))


def test_candidate_prefilter_keeps_every_pair_inside_the_new_landmark_gate():
    """The Euclidean prefilter is only a speed-up: compare it with the exact distance of every pair."""
    rng = np.random.default_rng(8)
    slam = FastSlam(FastSlamConfig(particles=30, q=0.1, seed=8))
    landmarks = rng.uniform([0.5, -2.0], [3.0, 2.0], size=(8, 2))
    for step in range(4):
        slam.predict([0.05, 0.0, 0.05])
        slam.update(observe([0.05 * step, 0, 0.05 * step], landmarks, rng), np.tile(NOISE, (8, 1, 1)))
    slam.predict([0.05, 0.0, 0.05])
    scan = observe([0.2, 0.0, 0.2], landmarks, rng) + rng.normal(scale=[0.1, 0.05], size=(8, 2))
    observations, noise = slam._checked_observations(scan, np.tile(NOISE, (8, 1, 1)))
    laser = sensor_poses(slam._poses, slam.config.laser_offset)
    pose_covariance = slam.estimate()[1]
    pairs = slam._candidate_pairs(laser, pose_covariance, observations, noise)
    kept = set(zip(pairs.particle.tolist(), pairs.observation.tolist(), pairs.slot.tolist()))
    inside = 0
    for particle, slot in zip(*np.nonzero(slam._active)):
        z, landmark_jacobian = predict_observations(laser[:, particle], slam._means[:, particle, slot])
        to_pose = pose_jacobian(landmark_jacobian, slam._poses[:, particle], laser[:, particle])
        covariance = (landmark_jacobian @ slam._covariances[:, :, particle, slot] @ landmark_jacobian.T
                      + to_pose @ pose_covariance @ to_pose.T + NOISE)
        for k, observation in enumerate(scan):
            innovation = observation - z
            innovation[1] = wrap_angle(innovation[1])
            if innovation @ np.linalg.solve(covariance, innovation) < slam.config.new_landmark_gate:
                inside += 1
                assert (particle, k, slot) in kept
    assert inside > 0
    assert len(kept) < slam._active.sum() * len(scan), 'the prefilter should also drop far pairs'


def test_reconfigure_takes_the_gates_and_refuses_the_rest_naming_them():
    slam = FastSlam(FastSlamConfig(particles=5))
    slam.update(observe([0, 0, 0], [[1.0, 0.0]]))
    wider = dataclasses.replace(slam.config, association_gate=12.0, new_landmark_gate=30.0)
    slam.reconfigure(wider)
    assert slam.config == wider and len(slam.landmarks(include_provisional=True)) == 1
    with pytest.raises(ValueError, match='particles, q'):
        slam.reconfigure(dataclasses.replace(wider, particles=6, q=0.5))
    with pytest.raises(ValueError, match='config'):
        slam.reconfigure({'association_gate': 5.0})
    assert slam.config == wider


def test_malformed_coverage_raises_value_error():
    from nao_fastslam.scan_landmarks import ScanCoverage
    slam = FastSlam(FastSlamConfig(particles=5))
    with pytest.raises(ValueError, match='coverage'):
        slam.update(np.zeros((0, 2)), None, ScanCoverage(0.0, 0.0, np.ones(5)))
    with pytest.raises(ValueError, match='coverage'):
        slam.update(np.zeros((0, 2)), None, ScanCoverage(0.0, 0.01, np.ones((2, 5))))
