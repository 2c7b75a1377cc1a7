"""motion.py: a moving obstacle's pose at sim time t (plain numpy: no pybullet, no rclpy)."""
import math

import numpy as np
import pytest

from nao_foql_sim.motion import MAX_SPEED_M_S, Motion

SQUARE = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))   # loop perimeter 4 m; pingpong period 6 m


def test_stands_at_waypoint_0_until_start_delay():
    motion = Motion(SQUARE, speed=0.5, mode='loop', start_delay=2.0)
    for t in (0.0, 1.0, 2.0):
        np.testing.assert_array_equal(motion.position(t), [0.0, 0.0])
        np.testing.assert_array_equal(motion.velocity(t), [0.0, 0.0])
    np.testing.assert_allclose(motion.position(2.0 + 1e-6), [0.5e-6, 0.0], atol=1e-12)
    np.testing.assert_allclose(motion.velocity(2.0 + 1e-6), [0.5, 0.0])
    np.testing.assert_allclose(motion.position(3.0), [0.5, 0.0])


def test_loop_follows_the_polyline_and_closes_it():
    motion = Motion(SQUARE, speed=1.0, mode='loop')
    expected = {0.5: (0.5, 0.0), 1.0: (1.0, 0.0), 1.5: (1.0, 0.5), 2.5: (0.5, 1.0), 3.0: (0.0, 1.0),
                3.5: (0.0, 0.5), 4.0: (0.0, 0.0), 4.25: (0.25, 0.0), 41.5: (1.0, 0.5)}
    for t, xy in expected.items():
        np.testing.assert_allclose(motion.position(t), xy, atol=1e-9, err_msg=f't={t}')
    np.testing.assert_allclose(motion.velocity(3.5), [0.0, -1.0])   # the closing segment, back to waypoint 0
    assert motion.period == pytest.approx(4.0)


def test_pingpong_walks_back_the_same_way():
    motion = Motion(SQUARE, speed=1.0, mode='pingpong')
    expected = {0.5: (0.5, 0.0), 2.5: (0.5, 1.0), 3.0: (0.0, 1.0), 3.5: (0.5, 1.0), 4.5: (1.0, 0.5),
                5.5: (0.5, 0.0), 6.0: (0.0, 0.0), 6.5: (0.5, 0.0)}
    for t, xy in expected.items():
        np.testing.assert_allclose(motion.position(t), xy, atol=1e-9, err_msg=f't={t}')
    np.testing.assert_allclose(motion.velocity(3.5), [1.0, 0.0])
    np.testing.assert_allclose(motion.velocity(4.5), [0.0, -1.0])
    assert motion.period == pytest.approx(6.0)


def test_constant_speed_along_the_route():
    motion = Motion(((0.0, 0.0), (3.0, 4.0), (3.0, -1.0)), speed=0.3, mode='pingpong', start_delay=1.0)
    times = np.arange(1.0, 80.0, 0.02)
    steps = np.linalg.norm(np.diff(motion.position(times), axis=0), axis=1)
    # chords at the turning points are shorter than the arc, never longer
    assert steps.max() == pytest.approx(0.3 * 0.02, rel=1e-9)
    assert np.median(steps) == pytest.approx(0.3 * 0.02, rel=1e-9)
    assert np.allclose(np.linalg.norm(motion.velocity(times[1:]), axis=-1), 0.3)


def test_arrays_of_times_give_arrays_of_positions():
    motion = Motion(SQUARE, speed=1.0, mode='loop')
    times = np.array([[0.5, 1.5], [2.5, 3.5]])
    assert motion.position(times).shape == (2, 2, 2)
    np.testing.assert_allclose(motion.position(times)[1, 0], [0.5, 1.0])
    assert motion.position(1.5).shape == (2,)


def test_two_waypoints_loop_and_pingpong_agree():
    a = Motion(((0.0, 0.0), (2.0, 0.0)), speed=0.4, mode='loop')
    b = Motion(((0.0, 0.0), (2.0, 0.0)), speed=0.4, mode='pingpong')
    times = np.linspace(0.0, 30.0, 301)
    np.testing.assert_allclose(a.position(times), b.position(times), atol=1e-12)


def test_repeated_waypoint_is_skipped():
    motion = Motion(((0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (1.0, 1.0)), speed=1.0, mode='pingpong')
    np.testing.assert_allclose(motion.position(1.5), [1.0, 0.5])
    np.testing.assert_allclose(motion.velocity(1.5), [0.0, 1.0])


@pytest.mark.parametrize('kwargs, word', [
    ({'waypoints': ((0.0, 0.0),)}, 'waypoints'),
    ({'waypoints': ((0.0, 0.0), (0.0, 0.0))}, 'same point'),
    ({'waypoints': ((0.0, 0.0), (math.nan, 0.0))}, 'finite'),
    ({'speed': 0.0}, 'speed'),
    ({'speed': MAX_SPEED_M_S + 1e-7}, 'speed'),
    ({'speed': math.inf}, 'speed'),
    ({'mode': 'once'}, 'mode'),
    ({'start_delay': -0.1}, 'start_delay'),
])
def test_invalid_motions_are_refused(kwargs, word):
    arguments = dict(waypoints=((0.0, 0.0), (1.0, 0.0)), speed=0.5, mode='loop', start_delay=0.0) | kwargs
    with pytest.raises(ValueError, match=word):
        Motion(**arguments)


def test_top_speed_is_accepted():
    assert Motion(((0.0, 0.0), (1.0, 0.0)), speed=MAX_SPEED_M_S, mode='loop').speed == 1.5
    with pytest.raises(ValueError, match='finite'):
        Motion(((0.0, 0.0), (1.0, 0.0)), speed=1.0, mode='loop').position(math.nan)


def test_clock_time_from_the_status_field():
    from nao_foql_sim.motion import clock_time
    np.testing.assert_array_equal(clock_time([10.0, 60.0, 61.5], math.nan), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(clock_time([10.0, 60.0, 61.5], 60.0), [0.0, 0.0, 1.5])
    assert clock_time(61.5, 60.0) == pytest.approx(1.5)
