"""Pose algebra: composition, inverse, map->odom correction and ROS covariance layouts."""
import numpy as np
import pytest

from nao_fastslam.geometry import (compose, covariance_ellipse, inverse, map_to_odom, pose_covariance_6x6,
                                   quaternion_from_yaw, relative_pose, wrap_angle, yaw_from_quaternion)


def test_wrap_angle_maps_into_one_turn_and_keeps_direction():
    angles = np.array([0.0, 3.0, -3.0, np.pi + 0.1, -np.pi - 0.1, 7.0, -20.0])
    wrapped = wrap_angle(angles)
    assert np.all(np.abs(wrapped) <= np.pi)
    np.testing.assert_allclose(np.sin(wrapped), np.sin(angles), atol=1e-12)
    np.testing.assert_allclose(np.cos(wrapped), np.cos(angles), atol=1e-12)
    assert wrap_angle(np.pi + 0.1) == pytest.approx(-np.pi + 0.1)


def test_compose_moves_along_the_heading():
    np.testing.assert_allclose(compose([1.0, 2.0, np.pi / 2], [0.5, 0.0, 0.2]), [1.0, 2.5, np.pi / 2 + 0.2],
                               atol=1e-12)


def test_inverse_and_relative_pose_undo_compose():
    rng = np.random.default_rng(1)
    poses = np.vstack([rng.uniform(-3, 3, (2, 50)), rng.uniform(-np.pi, np.pi, 50)])
    relatives = np.vstack([rng.uniform(-1, 1, (2, 50)), rng.uniform(-np.pi, np.pi, 50)])
    np.testing.assert_allclose(compose(poses, inverse(poses)), 0.0, atol=1e-12)
    np.testing.assert_allclose(relative_pose(poses, compose(poses, relatives)), relatives, atol=1e-12)


def test_map_to_odom_turns_odometry_into_the_map_estimate():
    map_pose, odom_pose = np.array([1.2, -0.3, 0.4]), np.array([1.0, 0.1, 0.25])
    correction = map_to_odom(map_pose, odom_pose)
    np.testing.assert_allclose(compose(correction, odom_pose), map_pose, atol=1e-12)


def test_pose_covariance_6x6_places_x_y_yaw():
    covariance = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 5.0], [3.0, 5.0, 6.0]])
    full = pose_covariance_6x6(covariance).reshape(6, 6)
    np.testing.assert_array_equal(full[np.ix_([0, 1, 5], [0, 1, 5])], covariance)
    assert full[2:5].sum() == 0.0 and full[:, 2:5].sum() == 0.0
    with pytest.raises(ValueError, match='covariance_3x3'):
        pose_covariance_6x6(np.eye(2))


def test_covariance_ellipse_axes_and_angle():
    rotation = np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    covariance = rotation @ np.diag([0.04, 0.01]) @ rotation.T
    major, minor, angle = covariance_ellipse(covariance, n_sigma=2.0)
    assert major == pytest.approx(0.4) and minor == pytest.approx(0.2)
    assert np.sin(angle - 0.3) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match='n_sigma'):
        covariance_ellipse(covariance, n_sigma=0.0)
    with pytest.raises(ValueError, match='covariance_2x2'):
        covariance_ellipse(np.eye(3))


@pytest.mark.parametrize('yaw', [0.0, 0.7, -2.5, np.pi - 1e-9])
def test_quaternion_round_trip(yaw):
    quaternion = quaternion_from_yaw(yaw)
    assert np.linalg.norm(quaternion) == pytest.approx(1.0)
    assert yaw_from_quaternion(*quaternion) == pytest.approx(yaw)


def test_yaw_ignores_the_sign_of_the_quaternion():
    x, y, z, w = quaternion_from_yaw(1.2)
    assert yaw_from_quaternion(-x, -y, -z, -w) == pytest.approx(1.2)
