"""The head laser (Hokuyo URG-04LX class, PLATFORM.md) cast with pybullet's rayTestBatch.

Ranges follow REP 117: +inf where nothing is within range_max, -inf where an
object is closer than range_min; valid readings get Gaussian noise and are
kept within [range_min, range_max].
"""
from dataclasses import dataclass
from math import floor, isfinite, radians

import numpy as np
import pybullet


@dataclass(frozen=True)
class LaserSpec:
    """Geometry, rate and noise of the scan, i.e. what a LaserScan message describes."""

    field_of_view_deg: float = 240.0
    increment_deg: float = 0.36
    range_min: float = 0.02
    range_max: float = 5.6
    rate_hz: float = 10.0
    range_noise_std: float = 0.01

    def __post_init__(self):
        positive = ('field_of_view_deg', 'increment_deg', 'range_min', 'range_max', 'rate_hz')
        for name in positive:
            value = getattr(self, name)
            if not (isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
        if self.field_of_view_deg > 360.0:
            raise ValueError(f'field_of_view_deg must be <= 360, got {self.field_of_view_deg!r}')
        if self.range_max <= self.range_min:
            raise ValueError(f'range_max must exceed range_min ({self.range_min!r}), got {self.range_max!r}')
        if not (isfinite(self.range_noise_std) and self.range_noise_std >= 0.0):
            raise ValueError(f'range_noise_std must be a finite number >= 0, got {self.range_noise_std!r}')

    @property
    def beam_count(self) -> int:
        """Beams across the field of view (667 for 240 deg at 0.36 deg)."""
        return floor(self.field_of_view_deg / self.increment_deg + 1e-9) + 1

    @property
    def angle_increment(self) -> float:
        return radians(self.increment_deg)

    @property
    def angle_min(self) -> float:
        """Bearing of the first beam (rad); the beams are symmetric about straight ahead."""
        return -0.5 * (self.beam_count - 1) * self.angle_increment

    @property
    def angle_max(self) -> float:
        return -self.angle_min

    @property
    def scan_period(self) -> float:
        return 1.0 / self.rate_hz

    def beam_angles(self) -> np.ndarray:
        return self.angle_min + self.angle_increment * np.arange(self.beam_count)


class HeadLaser:
    """Casts one scan in a pybullet world from a given laser pose."""

    def __init__(self, client: int, spec: LaserSpec, rng: np.random.Generator, num_threads: int = 1):
        self.spec = spec
        self._client = client
        self._rng = rng
        self._num_threads = num_threads
        angles = spec.beam_angles()
        self._directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)

    def scan(self, origin_xyz, yaw: float) -> np.ndarray:
        """Ranges (m) of one scan from a horizontal laser at origin_xyz heading yaw, beam order of LaserSpec."""
        spec = self.spec
        origin = np.asarray(origin_xyz, dtype=float)
        c, s = np.cos(yaw), np.sin(yaw)
        world_directions = self._directions @ np.array([[c, s], [-s, c]])
        ends = np.empty((spec.beam_count, 3))
        ends[:, :2] = origin[:2] + spec.range_max * world_directions
        ends[:, 2] = origin[2]
        starts = np.broadcast_to(origin, ends.shape)
        hits = pybullet.rayTestBatch(starts.tolist(), ends.tolist(), numThreads=self._num_threads,
                                     physicsClientId=self._client)
        fractions = np.fromiter((hit[2] if hit[0] >= 0 else np.inf for hit in hits), float, spec.beam_count)
        ranges = fractions * spec.range_max
        valid = np.isfinite(ranges) & (ranges >= spec.range_min)
        too_close = np.isfinite(ranges) & ~valid
        noisy = ranges[valid] + spec.range_noise_std * self._rng.standard_normal(np.count_nonzero(valid))
        ranges[valid] = np.clip(noisy, spec.range_min, spec.range_max)
        ranges[too_close] = -np.inf
        return ranges
