"""Moving bodies: clustering, tracking and velocities of the local map's moving returns (issue 12)."""
import math

import numpy as np
import pytest

from nao_foql_planner.moving_bodies import BodyTracker, BodyTrackerConfig, clusters, predicted_clearance

CONFIG = BodyTrackerConfig()


def arc(centre, radius=0.25, count=8):
    """The returns of a cylinder's side facing -x (the robot's view from the origin)."""
    angles = math.pi + np.linspace(-0.8, 0.8, count)
    return np.column_stack([centre[0] + radius * np.cos(angles), centre[1] + radius * np.sin(angles)])


@pytest.mark.parametrize('gap, groups', [(CONFIG.link_m, 1), (CONFIG.link_m + 1e-6, 2)])
def test_returns_within_link_m_are_one_body(gap, groups):
    assert len(clusters(np.array([[0.0, 0.0], [gap, 0.0]]), CONFIG.link_m)) == groups


def test_a_crossing_body_gets_its_velocity_once_seen_for_min_span_s():
    tracker, velocity = BodyTracker(), np.array([0.0, 0.3])
    for scan in range(4):                                  # 0.0 .. 0.3 s: span min_span_s at the fourth
        t = 0.1 * scan
        tracker.update(arc(np.array([1.2, -1.0]) + velocity * t), t)
        assert len(tracker.bodies) == 1
        assert (tracker.bodies[0].velocity is None) == (scan < 3)
    assert tracker.bodies[0].velocity == pytest.approx(velocity, abs=1e-9)


def test_two_bodies_keep_their_own_tracks_and_velocities():
    tracker = BodyTracker()
    for scan in range(10):
        t = 0.1 * scan
        tracker.update(np.vstack([arc((1.2, -1.0 + 0.25 * t)), arc((2.4, 1.0 - 0.35 * t))]), t)
    velocities = sorted((tuple(np.round(body.velocity, 6)) for body in tracker.bodies))
    assert velocities == [(0.0, -0.35), (0.0, 0.25)]


@pytest.mark.parametrize('unseen_for, kept', [(CONFIG.lost_after_s - 1e-6, True), (CONFIG.lost_after_s, False)])
def test_a_body_unseen_for_lost_after_s_is_dropped(unseen_for, kept):
    tracker = BodyTracker()
    tracker.update(arc((1.0, 0.0)), 0.0)
    tracker.update(np.empty((0, 2)), unseen_for)
    assert (len(tracker.bodies) == 1) == kept


def test_a_jump_beyond_the_gate_starts_a_new_body():
    tracker = BodyTracker()
    tracker.update(arc((1.0, 0.0)), 0.0)
    tracker.update(arc((1.0, CONFIG.gate_m + 0.01)), 0.1)
    assert sorted(body.track_id for body in tracker.bodies) == [0, 1]


def test_a_fit_faster_than_max_speed_is_not_believed():
    tracker = BodyTracker(BodyTrackerConfig(gate_m=5.0))
    for scan in range(4):
        tracker.update(arc((1.0, 0.25 * scan)), 0.1 * scan)    # 2.5 m/s
    assert tracker.bodies[0].velocity is None


def test_the_clearance_carries_the_returns_along_from_when_they_were_seen():
    tracker = BodyTracker()
    for scan in range(5):
        tracker.update(np.array([[1.0, -1.0 + 0.1 * scan]]), 0.1 * scan)   # 1 m/s along +y, at (1, -0.6) at 0.4 s
    times = np.array([0.0, 0.5, 1.0])
    robot = np.zeros((3, 2))
    # at 0.5 s (0.1 s after the last scan): the body at (1, -0.6 + 0.6) = (1, 0), closest to the robot at the origin
    assert predicted_clearance(tracker.bodies, robot, times, now=0.5) == pytest.approx(1.0)
    assert predicted_clearance(tracker.bodies, robot, times[:1], now=0.4) == pytest.approx(math.hypot(1.0, 0.6))
    assert predicted_clearance([], robot, times, now=0.5) == math.inf


@pytest.mark.parametrize('field, value', [('link_m', 0.0), ('gate_m', math.nan), ('min_span_s', 2.0),
                                          ('lost_after_s', True)])
def test_bad_configuration_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        BodyTrackerConfig(**{field: value})
