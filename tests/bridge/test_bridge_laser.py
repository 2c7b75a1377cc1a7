"""The laser head's ALMemory array resampled to the simulator's scan geometry (naoqi_laser.py)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from fake_naoqi import FakeNao
from link_helpers import beam_of
from nao_foql_sim.laser import LaserSpec
from nao_foql_sim.naoqi_laser import (
    URG_OPENING_RAD, URG_STEP_RAD, detecting_length_mm, laser_head_ranges, requested_opening)
from nao_foql_sim.scenario import Obstacle, Pose2D, Scenario

SPEC = LaserSpec()
WIDE = (-2.2, 2.2)


def row(length_mm, angle):
    return [length_mm, angle, length_mm * math.cos(angle), length_mm * math.sin(angle)]


def test_a_return_lands_on_the_beam_its_bearing_rounds_to_and_the_rest_is_unknown():
    """A beam without a row may be an URG error code (a black surface): NaN, REP 117's erroneous reading."""
    angle = 0.5
    ranges = laser_head_ranges([row(1234, angle), [0, 0.0, 0, 0]], SPEC, WIDE)
    assert ranges.shape == (SPEC.beam_count,) == (667,)
    assert ranges[beam_of(angle)] == pytest.approx(1.234)
    others = np.delete(ranges, beam_of(angle))
    assert np.all(np.isnan(others))


def test_beams_without_a_row_are_no_return_when_asked():
    angle = 0.5
    ranges = laser_head_ranges([row(1234, angle)], SPEC, WIDE, missing=math.inf)
    assert ranges[beam_of(angle)] == pytest.approx(1.234)
    assert np.all(np.delete(ranges, beam_of(angle)) == np.inf)   # WIDE covers the whole scan


def test_padding_rows_are_ignored_but_a_return_straight_ahead_is_kept():
    """ALLaser pads with zero rows; a real return at angle 0.0 has a length and must survive."""
    ranges = laser_head_ranges([row(800, 0.0)] + [[0, 0.0, 0, 0]] * 5, SPEC, WIDE)
    assert ranges[beam_of(0.0)] == pytest.approx(0.8)
    assert np.count_nonzero(np.isfinite(ranges)) == 1


def test_two_returns_on_one_beam_keep_the_nearer():
    angle = 1.0
    ranges = laser_head_ranges([row(2000, angle), row(1500, angle + 0.001)], SPEC, WIDE)
    assert ranges[beam_of(angle)] == pytest.approx(1.5)


def test_beams_outside_the_opening_are_not_measured():
    opening = (-1.0, 1.0)
    ranges = laser_head_ranges([], SPEC, opening, missing=math.inf)
    angles = SPEC.beam_angles()
    inside = (angles >= opening[0] - URG_STEP_RAD / 2) & (angles <= opening[1] + URG_STEP_RAD / 2)
    assert np.all(np.isnan(ranges[~inside]))
    assert np.all(ranges[inside] == np.inf)


def test_head_yaw_turns_the_bearings_and_the_opening():
    """With the head turned 0.3 rad left, a return at 0.2 rad in the head is 0.5 rad off base_link's heading."""
    yaw = 0.3
    ranges = laser_head_ranges([row(1000, 0.2)], SPEC, (-2.0, 2.0), head_yaw=yaw, missing=math.inf)
    assert ranges[beam_of(0.2 + yaw)] == pytest.approx(1.0)
    assert ranges[beam_of(2.05)] == np.inf          # 1.75 rad in the head: measured, nothing there
    assert np.isnan(ranges[beam_of(-1.75)])         # -2.05 rad in the head: outside the opening


def test_returns_beyond_the_spec_range_are_no_return_and_closer_ones_too_close():
    ranges = laser_head_ranges([row(6000, 0.1), row(10, -0.1)], SPEC, WIDE)
    assert ranges[beam_of(0.1)] == np.inf
    assert ranges[beam_of(-0.1)] == -np.inf


@pytest.mark.parametrize('points, opening, head_yaw, argument', [
    ([[1, 2, 3]], WIDE, 0.0, 'points'),
    ([[np.nan, 0.0, 0, 0]], WIDE, 0.0, 'points'),
    ([], (1.0, -1.0), 0.0, 'opening'),
    ([], WIDE, math.inf, 'head_yaw'),
])
def test_bad_input_is_refused_naming_the_argument(points, opening, head_yaw, argument):
    with pytest.raises(ValueError, match=argument):
        laser_head_ranges(points, SPEC, opening, head_yaw)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(20, 5600), st.floats(-2.09, 2.09)), max_size=40),
       st.floats(-0.5, 0.5))
def test_every_return_is_kept_or_beaten_by_a_nearer_one_and_nothing_is_invented(returns, head_yaw):
    ranges = laser_head_ranges([row(length, angle) for length, angle in returns], SPEC, WIDE, head_yaw)
    lengths = {length / 1000.0 for length, _ in returns}
    assert all(value in lengths for value in ranges[np.isfinite(ranges)])
    for length, angle in returns:
        beam = beam_of(angle + head_yaw)
        if 0 <= beam < SPEC.beam_count:
            assert ranges[beam] <= length / 1000.0


def test_requested_opening_and_length_are_the_spec_within_the_urg_limits():
    assert requested_opening(SPEC) == (SPEC.angle_min, SPEC.angle_max)
    assert requested_opening(LaserSpec(field_of_view_deg=300.0)) == URG_OPENING_RAD
    assert detecting_length_mm(SPEC) == (20, 5600)


def test_a_fake_laser_head_scan_sees_a_pole_at_its_range_and_bearing():
    """End to end with the fake's ALLaser array: a pole 1.2 m away at 30 deg left, robot at the origin."""
    bearing, distance, radius = math.radians(30.0), 1.2, 0.05
    pole = Obstacle('cylinder', distance * math.cos(bearing), distance * math.sin(bearing), height=0.6,
                    landmark=True, radius=radius)
    scenario = Scenario('one_pole', Pose2D(0.0, 0.0), (3.0, 0.0), (pole,), (), 0.02)
    nao = FakeNao(scenario, world_offset=(0.0, 0.0, 0.0), room=False)
    nao.set_laser(on=True, opening=requested_opening(SPEC), lengths=detecting_length_mm(SPEC))
    ranges = laser_head_ranges(nao.laser_value(), SPEC, tuple(nao.laser_opening()))
    nearest = int(np.nanargmin(ranges))
    assert ranges[nearest] == pytest.approx(distance - radius, abs=0.002)
    assert SPEC.beam_angles()[nearest] == pytest.approx(bearing, abs=2 * SPEC.angle_increment)
    hits = np.flatnonzero(np.isfinite(ranges))
    half_width = math.asin(radius / distance)
    assert np.all(np.abs(SPEC.beam_angles()[hits] - bearing) <= half_width + SPEC.angle_increment)
