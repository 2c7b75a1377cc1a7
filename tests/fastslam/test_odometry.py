"""OdometryPairing: each scan gets the odometry at its stamp; it waits for /odom, not once /odom has stopped."""
import math

import numpy as np
import pytest

from nao_fastslam.odometry import OdometryPairing, interpolate_pose

MS = 1_000_000
TIMEOUT = 500 * MS


def pairing_with_odometry(*stamps_ms, max_waiting=20):
    """A pairing that has seen /odom at the given stamps, the pose at t ms being [t / 1000, 0, t / 100]."""
    pairing = OdometryPairing(capacity=200, timeout_ns=TIMEOUT, max_waiting=max_waiting)
    for stamp in stamps_ms:
        assert pairing.odometry(stamp * MS, [stamp / 1000, 0.0, stamp / 100]) == []
    return pairing


def test_a_scan_with_its_odometry_already_there_is_ready_at_once_with_that_pose():
    pairing = pairing_with_odometry(0, 20, 40)
    [ready] = pairing.scan(40 * MS, 'scan')
    assert (ready.stamp_ns, ready.scan, ready.odom_stamp_ns) == (40 * MS, 'scan', 40 * MS)
    np.testing.assert_array_equal(ready.odom_pose, [0.04, 0.0, 0.4])


def test_a_scan_ahead_of_the_odometry_waits_until_odometry_reaches_its_stamp():
    """The rclpy executor handed the node the scan before the /odom published with it."""
    pairing = pairing_with_odometry(0, 20)
    assert pairing.scan(40 * MS, 'scan') == []
    assert pairing.odometry(30 * MS, [0.03, 0.0, 0.3]) == [], 'not there yet'
    [ready] = pairing.odometry(40 * MS, [0.04, 0.0, 0.4])
    assert ready.scan == 'scan' and ready.odom_stamp_ns == 40 * MS
    np.testing.assert_array_equal(ready.odom_pose, [0.04, 0.0, 0.4])


def test_between_two_odometry_stamps_the_pose_is_interpolated():
    pairing = pairing_with_odometry(0, 20)
    assert pairing.scan(25 * MS, 'scan') == []
    [ready] = pairing.odometry(40 * MS, [0.04, 0.0, 0.4])
    assert ready.odom_stamp_ns == 25 * MS
    np.testing.assert_allclose(ready.odom_pose, [0.025, 0.0, 0.25])


def test_waiting_scans_are_released_in_order_by_the_odometry_that_reaches_them():
    pairing = pairing_with_odometry(0)
    assert pairing.scan(100 * MS, 'first') == [] and pairing.scan(200 * MS, 'second') == []
    assert [ready.scan for ready in pairing.odometry(150 * MS, [0.15, 0.0, 1.5])] == ['first']
    assert [ready.scan for ready in pairing.odometry(250 * MS, [0.25, 0.0, 2.5])] == ['second']


def test_once_the_odometry_has_stopped_every_waiting_scan_is_released_with_what_there_is():
    """No /odom since the previous scan, and this one more than the timeout after the newest."""
    pairing = pairing_with_odometry(0)
    assert pairing.scan(300 * MS, 'first') == []
    assert pairing.scan(500 * MS, 'second') == [], 'exactly the timeout after the odometry still waits'
    released = pairing.scan(500 * MS + 1, 'third')
    assert [ready.scan for ready in released] == ['first', 'second', 'third']
    assert all(ready.odom_stamp_ns == 0 for ready in released), 'the newest odometry before them'


def test_a_backlog_of_odometry_still_arriving_is_waited_for_beyond_the_timeout():
    """A node that fell behind: its /odom queue lags the scans by more than the timeout, but /odom keeps coming."""
    pairing = pairing_with_odometry(0)
    assert pairing.scan(600 * MS, 'first') == [], 'odometry came since the previous scan'
    assert pairing.odometry(20 * MS, [0.02, 0.0, 0.2]) == []
    assert pairing.scan(700 * MS, 'second') == []
    assert [ready.scan for ready in pairing.odometry(650 * MS, [0.65, 0.0, 6.5])] == ['first']
    [ready] = pairing.odometry(700 * MS, [0.7, 0.0, 7.0])
    assert ready.scan == 'second' and ready.odom_stamp_ns == 700 * MS


def test_at_most_max_waiting_scans_wait_for_odometry_that_never_catches_up():
    pairing = pairing_with_odometry(0, max_waiting=2)
    assert pairing.scan(100 * MS, 'first') == []
    assert pairing.odometry(10 * MS, [0.01, 0.0, 0.1]) == []
    assert pairing.scan(200 * MS, 'second') == []
    assert pairing.odometry(20 * MS, [0.02, 0.0, 0.2]) == []
    [ready] = pairing.scan(300 * MS, 'third')
    assert ready.scan == 'first' and ready.odom_stamp_ns == 20 * MS


def test_without_any_odometry_a_scan_is_ready_at_once_without_a_pose():
    [ready] = OdometryPairing(capacity=200, timeout_ns=TIMEOUT, max_waiting=20).scan(100 * MS, 'scan')
    assert ready.odom_stamp_ns is None and ready.odom_pose is None


def test_a_scan_older_than_every_odometry_kept_gets_the_oldest():
    pairing = OdometryPairing(capacity=3, timeout_ns=TIMEOUT, max_waiting=20)
    for stamp in (0, 20, 40, 60):
        pairing.odometry(stamp * MS, [stamp, 0.0, 0.0])
    [ready] = pairing.scan(10 * MS, 'scan')
    assert ready.odom_stamp_ns == 20 * MS, 'capacity 3 kept 20, 40 and 60'


def test_clear_forgets_the_odometry_and_drops_the_waiting_scans():
    pairing = pairing_with_odometry(0)
    assert pairing.scan(100 * MS, 'before the jump') == []
    pairing.clear()
    assert pairing.odometry(200 * MS, [0.2, 0.0, 2.0]) == []
    assert pairing.pose_at(0) == (200 * MS, pytest.approx(np.array([0.2, 0.0, 2.0])))


def test_the_heading_is_interpolated_along_the_shorter_turn():
    pose = interpolate_pose([0.0, 0.0, math.pi - 0.1], [1.0, 2.0, -math.pi + 0.1], 0.25)
    np.testing.assert_allclose(pose, [0.25, 0.5, math.pi - 0.05])
    np.testing.assert_allclose(interpolate_pose([0.0, 0.0, 0.1], [0.0, 0.0, 0.3], 1.0), [0.0, 0.0, 0.3])
