"""The safety stop over time: stale and late scans, missing and non-finite commands, several publishers."""
import math

import numpy as np
import pytest

from nao_safety.safety_stop import SafetyStop, SafetyStopConfig
from nao_safety.stop_zone import (BAD_COMMAND, CLEAR, NO_COMMAND, OBSTACLE, SCAN_BLIND, SCAN_STALE, ScanInBase,
                                  StopZoneConfig)

WALK = (0.16, 0.0, 0.0, 0.0, 0.0, 0.0)
TURN = (0.0, 0.0, 0.0, 0.0, 0.0, 0.5)
BACK = (-0.08, 0.0, 0.0, 0.0, 0.0, 0.0)
TIMEOUT = SafetyStopConfig().scan_timeout_s


def scan(*points, valid=True):
    bearings = np.linspace(-math.radians(120.0), math.radians(120.0), 667)
    return ScanInBase(directions=np.column_stack([np.cos(bearings), np.sin(bearings)]),
                      points=np.array(points, dtype=float).reshape(-1, 2), valid=np.full(667, valid))


CLEAR_SCAN = scan()
OBSTACLE_SCAN = scan(*[(0.2, 0.0)] * 3)
BLIND_SCAN = scan(valid=False)


def walking(now=0.0, beams=CLEAR_SCAN):
    stop = SafetyStop()
    assert stop.add_scan(now, now, beams) is None
    return stop


def test_a_clear_scan_passes_a_walking_command():
    decision = walking().set_command(0.0, WALK)
    assert not decision.stopped and decision.reason == CLEAR


def test_no_scan_yet_is_stale():
    assert SafetyStop().set_command(0.0, WALK).reason == SCAN_STALE


def test_stale_after_scan_timeout_exactly_not_before():
    stop = walking(now=0.0)
    stop.set_command(TIMEOUT, WALK)
    assert not stop.decide(TIMEOUT).stopped                       # age == timeout: still fresh (<=)
    assert stop.decide(TIMEOUT + 1e-6).reason == SCAN_STALE


def test_stale_stops_turning_in_place_too():
    stop = walking(now=0.0)
    assert not stop.set_command(0.1, TURN).stopped
    assert stop.set_command(TIMEOUT + 0.01, TURN).reason == SCAN_STALE


def test_no_command_after_command_timeout_exactly_not_before():
    stop = walking(now=0.0)
    stop.set_command(0.0, (0.0,) * 6)
    timeout = stop.config.command_timeout_s
    stop.add_scan(timeout, timeout, CLEAR_SCAN)
    assert not stop.decide(timeout).stopped
    assert stop.decide(timeout + 1e-6).reason == NO_COMMAND


def test_no_command_ever_is_a_stop():
    assert walking().decide(0.0).reason == NO_COMMAND


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize('index', [0, 1, 5, 2])
def test_a_non_finite_command_is_a_stop(bad, index):
    command = list(WALK)
    command[index] = bad
    decision = walking().set_command(0.0, command)
    assert decision.stopped and decision.reason == BAD_COMMAND


def test_the_first_occupied_scan_stops_the_last_command():
    stop = walking(now=0.0)
    assert not stop.set_command(0.0, WALK).stopped
    stop.add_scan(0.1, 0.1, OBSTACLE_SCAN)
    decision = stop.decide(0.1)
    assert decision.stopped and decision.reason == OBSTACLE and decision.points_in_zone == 3


def test_release_once_every_recent_scan_is_clear():
    stop = walking(now=0.0, beams=OBSTACLE_SCAN)
    stop.set_command(0.0, WALK)
    for step in range(1, 4):   # 0.1 .. 0.3 s: the occupied scan of 0.0 s is still recent
        now = 0.1 * step
        stop.add_scan(now, now, CLEAR_SCAN)
        assert stop.set_command(now, WALK).reason == OBSTACLE
    stop.add_scan(0.4, 0.4, CLEAR_SCAN)
    assert stop.set_command(0.4, WALK).reason == CLEAR


def test_a_second_publisher_sending_clear_scans_never_releases_a_stop():
    stop = walking(now=0.0, beams=OBSTACLE_SCAN)
    for step in range(1, 30):
        now = 0.1 * step
        assert stop.add_scan(now, now - 0.05, OBSTACLE_SCAN) is None      # the laser
        stop.add_scan(now, now, CLEAR_SCAN)                                # bogus, all +inf
        assert stop.set_command(now, WALK).reason == OBSTACLE


def test_a_bogus_publisher_stamping_ahead_does_not_silence_the_laser():
    """Its stamps make the laser's look out of order: those still stop the robot."""
    stop = walking(now=0.0)
    for step in range(1, 30):
        now = 0.1 * step
        stop.add_scan(now, now + 0.3, CLEAR_SCAN)                          # bogus, ahead of the clock
        problem = stop.add_scan(now, now, OBSTACLE_SCAN)                   # the laser
        assert problem is not None and 'not newer' in problem
        assert stop.set_command(now, WALK).reason == OBSTACLE


def test_a_blind_scan_from_either_publisher_stops():
    stop = walking(now=0.0)
    stop.add_scan(0.05, 0.05, BLIND_SCAN)
    assert stop.set_command(0.05, WALK).reason == SCAN_BLIND


def test_duplicate_stamps_are_not_fresh():
    stop = walking(now=0.0)
    problem = stop.add_scan(0.1, 0.0, CLEAR_SCAN)
    assert 'not newer' in problem and 'duplicate' in problem
    stop.set_command(0.3, WALK)
    assert stop.decide(TIMEOUT + 0.01).reason == SCAN_STALE   # the duplicate, 0.1 s newer, does not refresh


def test_scans_stamped_behind_the_newest_never_refresh():
    stop = SafetyStop()
    assert stop.add_scan(0.0, 0.3, CLEAR_SCAN) is None        # ahead of the clock, within scan_timeout_s: fresh
    assert 'not newer' in stop.add_scan(0.2, 0.2, CLEAR_SCAN)
    assert 'not newer' in stop.add_scan(0.3, 0.25, CLEAR_SCAN)
    assert not stop.set_command(0.3, WALK).stopped
    assert stop.decide(0.36).reason == SCAN_STALE              # the fresh one counts from its arrival at 0.0


def test_a_late_scan_is_dropped():
    stop = SafetyStop()
    problem = stop.add_scan(1.0, 1.0 - TIMEOUT - 0.01, CLEAR_SCAN)
    assert 'ago' in problem and 'dropped' in problem
    assert stop.set_command(1.0, WALK).reason == SCAN_STALE


def test_a_scan_stamped_ahead_of_the_clock_is_dropped():
    stop = SafetyStop()
    problem = stop.add_scan(1.0, 1.0 + TIMEOUT + 0.01, CLEAR_SCAN)
    assert 'ahead of the clock' in problem and 'dropped' in problem
    assert stop.set_command(1.0, WALK).reason == SCAN_STALE


def test_a_scan_ages_from_the_older_of_stamp_and_arrival():
    stop = SafetyStop()
    assert stop.add_scan(1.0, 0.9, OBSTACLE_SCAN) is None    # arrives 0.1 s after its stamp
    stop.set_command(1.0, WALK)
    assert stop.decide(0.9 + TIMEOUT).reason == OBSTACLE
    assert stop.decide(0.9 + TIMEOUT + 0.01).reason == SCAN_STALE


def test_moving_away_passes_while_walking_on_is_stopped():
    stop = walking(beams=OBSTACLE_SCAN)
    assert stop.set_command(0.0, WALK).reason == OBSTACLE
    assert not stop.set_command(0.0, BACK).stopped


def test_the_clock_going_back_forgets_scans_and_command():
    stop = walking(now=5.0)
    stop.set_command(5.0, WALK)
    assert stop.check_clock(5.0) == 0.0
    assert stop.check_clock(0.5) == pytest.approx(4.5)
    assert stop.decide(0.5).reason == NO_COMMAND
    assert stop.add_scan(0.5, 0.5, CLEAR_SCAN) is None        # not "out of order" against the old stamps
    assert not stop.set_command(0.5, WALK).stopped


def test_runtime_config_changes_apply_to_the_next_decision():
    stop = walking(beams=scan(*[(0.4, 0.0)] * 3))
    assert not stop.set_command(0.0, WALK).stopped
    stop.config = SafetyStopConfig(zone=StopZoneConfig(stop_distance_m=0.5))
    assert stop.decide(0.0).reason == OBSTACLE


@pytest.mark.parametrize('name', ['scan_timeout_s', 'command_timeout_s'])
@pytest.mark.parametrize('value', [0.0, -1.0, math.nan, math.inf])
def test_timeouts_must_be_positive_and_finite(name, value):
    with pytest.raises(ValueError, match=f'{name} must be a finite number > 0'):
        SafetyStopConfig(**{name: value})
