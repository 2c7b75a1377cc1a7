"""Motion model (Eq. 1) statistics and frame, observation model (Eq. 2-3) and numerical Jacobian checks."""
import numpy as np
import pytest

from nao_fastslam.models import (expected_observations, landmark_from_observation, map_increment, motion_noise_std,
                                 pose_jacobian, predict_observations, sample_motion, sensor_poses, travel)

LASER_OFFSET = np.array([0.05, 0.02, 0.1])


def numerical_jacobian(function, point, step=1e-6):
    """Central differences of a vector function, one column per component of point."""
    point = np.asarray(point, dtype=float)
    columns = [(function(point + step * unit) - function(point - step * unit)) / (2.0 * step)
               for unit in np.eye(len(point))]
    return np.stack(columns, axis=-1)


def test_noise_std_follows_q_per_tenth_of_a_metre_and_counts_turning():
    assert motion_noise_std([0.1, 0.0, 0.0], 0.02) == pytest.approx(0.02)
    assert motion_noise_std([0.0, 0.4, 0.0], 0.02) == pytest.approx(0.04)
    assert travel([0.0, 0.0, -1.0]) == pytest.approx(0.1)
    assert motion_noise_std([0.0, 0.0, 0.0], 0.02) == 0.0
    with pytest.raises(ValueError, match='q must be'):
        motion_noise_std([0.1, 0.0, 0.0], -0.01)


def test_noise_convention_matches_the_simulator():
    simulator = pytest.importorskip('nao_foql_sim.motion_model')
    increments = np.array([[0.1, 0.0, 0.0], [0.03, -0.04, 0.2], [0.0, 0.0, 1.5]])
    np.testing.assert_allclose(motion_noise_std(increments.T, 0.02), simulator.noise_std(increments, 0.02))


def test_increment_is_rotated_by_each_particle_heading():
    poses = np.array([[0.0, 1.0], [0.0, 1.0], [0.0, np.pi / 2]])
    moved = sample_motion(poses, [0.2, 0.0, 0.1], q=0.0, rng=np.random.default_rng(0))
    np.testing.assert_allclose(moved, [[0.2, 1.0], [0.0, 1.2], [0.1, np.pi / 2 + 0.1]], atol=1e-12)


def test_sampled_motion_has_the_modelled_mean_and_spread():
    count = 40000
    poses = np.zeros((3, count))
    poses[2] = 0.5
    body_increment = np.array([0.3, 0.0, 0.0])
    moved = sample_motion(poses, body_increment, q=0.02, rng=np.random.default_rng(7))
    expected_mean = poses[:, 0] + map_increment(poses[:, 0], body_increment)
    expected_std = 0.02 * np.sqrt(3.0)
    standard_error = expected_std / np.sqrt(count)
    np.testing.assert_allclose(moved.mean(axis=1), expected_mean, atol=5 * standard_error)
    np.testing.assert_allclose(moved.std(axis=1), expected_std, rtol=0.03)


def test_observation_inverts_landmark_placement_with_laser_offset():
    robot = np.array([0.4, -0.2, 2.5])
    laser = sensor_poses(robot, LASER_OFFSET)
    z = np.array([1.7, -0.6])
    landmark, _ = landmark_from_observation(laser, z)
    np.testing.assert_allclose(expected_observations(laser, landmark), z, atol=1e-12)
    np.testing.assert_allclose(predict_observations(laser, landmark)[0], z, atol=1e-12)


def test_laser_pose_uses_the_mounting_offset():
    np.testing.assert_allclose(sensor_poses([1.0, 1.0, np.pi / 2], [0.1, 0.0, 0.2]), [1.0, 1.1, np.pi / 2 + 0.2],
                               atol=1e-12)


def test_landmark_jacobian_matches_finite_differences():
    laser = np.array([0.3, -0.1, 0.7])
    landmark = np.array([1.1, 0.9])
    _, analytic = predict_observations(laser, landmark)
    numeric = numerical_jacobian(lambda m: expected_observations(laser, m), landmark)
    np.testing.assert_allclose(analytic, numeric, atol=1e-7)


def test_inverse_observation_jacobian_matches_finite_differences():
    laser = np.array([0.3, -0.1, 0.7])
    z = np.array([2.2, -1.1])
    _, analytic = landmark_from_observation(laser, z)
    numeric = numerical_jacobian(lambda zz: landmark_from_observation(laser, zz)[0], z)
    np.testing.assert_allclose(analytic, numeric, atol=1e-7)


def test_pose_jacobian_with_laser_offset_matches_finite_differences():
    robot = np.array([0.3, -0.1, 0.7])
    landmark = np.array([1.4, 0.6])
    laser = sensor_poses(robot, LASER_OFFSET)
    _, landmark_jacobian = predict_observations(laser, landmark)
    analytic = pose_jacobian(landmark_jacobian, robot, laser)
    numeric = numerical_jacobian(lambda pose: expected_observations(sensor_poses(pose, LASER_OFFSET), landmark), robot)
    np.testing.assert_allclose(analytic, numeric, atol=1e-7)


def test_models_broadcast_over_particles_and_landmarks():
    rng = np.random.default_rng(3)
    lasers = np.vstack([rng.normal(size=(2, 4)), rng.uniform(-np.pi, np.pi, 4)])
    landmarks = rng.normal(size=(2, 4, 5)) + 3.0
    z, jacobian = predict_observations(lasers[:, :, None], landmarks)
    assert z.shape == (2, 4, 5) and jacobian.shape == (2, 2, 4, 5)
    single, single_jacobian = predict_observations(lasers[:, 2], landmarks[:, 2, 3])
    np.testing.assert_allclose(z[:, 2, 3], single)
    np.testing.assert_allclose(jacobian[:, :, 2, 3], single_jacobian)
