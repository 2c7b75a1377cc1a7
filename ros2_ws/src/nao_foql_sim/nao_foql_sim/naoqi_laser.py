"""NAO's laser head, as NAOqi's ALLaser reports it, resampled to the simulator's scan geometry.

ALLaser (the module that drives the Hokuyo URG-04LX of the laser head) writes
one array to ALMemory "Device/Laser/Value": up to 769 entries
[length_mm, angle_rad, x_mm, y_mm]. Only beams whose length lies within the
detecting length (setDetectingLength, 20-5600 mm) and whose angle lies within
the opening (setOpeningAngle) are written, packed at the front; the rest of
the array is zeros. Angles are URG steps of 2*pi/1024 rad (0.35 deg) from
straight ahead of the head, counter-clockwise positive; ALMemory
"Device/Laser/MinAngle" and "MaxAngle" hold the opening actually applied.
(ALLaser's source, Aldebaran 2010-2011, urgThread and setOpeningAngle; the ROS
1 nao_driver's nao_laser.py reads the array the same way.)

The simulator publishes LaserSpec's geometry (667 beams of 0.36 deg over
240 deg, symmetric about straight ahead), and every consumer is written for
it, so each laser-head return goes to the beam its bearing rounds to. Where
two returns fall on one beam the nearer one is kept: for obstacle avoidance
the near surface is the one that matters.

A beam inside the opening that got no row is NaN by default. ALLaser writes
a row only for a length within the detecting length, so a missing row is
either "nothing within 5.6 m" or one of the URG's error codes (lengths below
20 mm, returned for dark, glossy or too-close surfaces and too-weak echoes);
the array cannot tell them apart. REP 117 keeps +inf for "no return within
range" and NaN for an erroneous reading, and every consumer here reads NaN as
unknown, never as free: a black obstacle must not become free space.
missing=inf restores "no return" for rooms that are all within the laser's
range and surfaces that all reflect. A beam outside the opening is NaN (not
measured). Returns beyond LaserSpec.range_max are +inf; returns closer than
the detecting minimum are dropped by ALLaser itself, so -inf appears only if
the detecting length was set below LaserSpec.range_min.
"""
from math import inf, isfinite, nan, pi

import numpy as np

from nao_foql_sim.laser import LaserSpec

URG_STEP_RAD = 2.0 * pi / 1024
"""Angular step of the URG-04LX as ALLaser indexes it (1024 steps per turn)."""

URG_OPENING_RAD = (-2.35619449, 2.092349795)
"""The widest opening ALLaser.setOpeningAngle accepts (its parameter documentation)."""

MISSING_BEAM_VALUES = {'nan': nan, 'inf': inf}
"""The node's missing_beam_value choices: what a beam without a row becomes (see the module docstring)."""


def requested_opening(spec: LaserSpec) -> tuple[float, float]:
    """The opening to ask ALLaser for: LaserSpec's field of view, within what the URG can do."""
    return max(spec.angle_min, URG_OPENING_RAD[0]), min(spec.angle_max, URG_OPENING_RAD[1])


def detecting_length_mm(spec: LaserSpec) -> tuple[int, int]:
    """ALLaser.setDetectingLength arguments (integer millimetres) for LaserSpec's range."""
    return round(spec.range_min * 1000.0), round(spec.range_max * 1000.0)


def laser_head_ranges(points, spec: LaserSpec, opening: tuple[float, float], head_yaw: float = 0.0,
                      missing: float = nan) -> np.ndarray:
    """Ranges (m) in LaserSpec's beam order from a "Device/Laser/Value" array.

    points: the ALMemory array, rows [length_mm, angle_rad, x_mm, y_mm] (zero
    rows are padding). opening: (min, max) angle ALLaser applied, in the head's
    frame. head_yaw: HeadYaw (rad) when the scan was taken; the laser turns
    with the head, so bearings in base_link's heading are angle + head_yaw.
    missing: the value of a beam inside the opening without a row (NaN or +inf).
    """
    table = np.asarray(points, dtype=float)
    if table.size == 0:
        table = table.reshape(0, 4)
    if table.ndim != 2 or table.shape[1] != 4:
        raise ValueError(f'points must be rows of [length_mm, angle_rad, x_mm, y_mm], got shape {table.shape}')
    if not np.all(np.isfinite(table)):
        raise ValueError('points must be finite, got NaN or infinite values')
    low, high = opening
    if not (isfinite(low) and isfinite(high) and low < high):
        raise ValueError(f'opening must be two finite angles (min, max) with min < max, got {opening!r}')
    if not isfinite(head_yaw):
        raise ValueError(f'head_yaw must be finite, got {head_yaw!r}')

    returned = table[table[:, 0] > 0.0]
    beams = np.rint((returned[:, 1] + head_yaw - spec.angle_min) / spec.angle_increment).astype(int)
    on_scan = (beams >= 0) & (beams < spec.beam_count)
    ranges = np.full(spec.beam_count, missing)
    np.fmin.at(ranges, beams[on_scan], returned[on_scan, 0] / 1000.0)   # fmin: a return beats a NaN
    ranges[ranges > spec.range_max] = np.inf
    ranges[ranges < spec.range_min] = -np.inf

    head_frame_angles = spec.beam_angles() - head_yaw
    measured = (head_frame_angles >= low - URG_STEP_RAD / 2) & (head_frame_angles <= high + URG_STEP_RAD / 2)
    ranges[~measured] = np.nan
    return ranges
