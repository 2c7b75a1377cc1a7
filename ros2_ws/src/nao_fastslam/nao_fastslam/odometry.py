"""The odometry pose at each scan's stamp (no rclpy: stamps are integer nanoseconds).

A scan must be placed where the robot was when it was taken. rclpy's executor
takes one message per ready subscription and turn, so a node that has fallen
behind handles a scan while the /odom messages published with it (the
simulator sends /odom for the same instant just before the scan) still wait in
their queue. Paired with the newest /odom received, 45-48 % of the scans of a
recorded long_course mission got a pose 0.02-0.18 s old; turning, that put the
laser up to 0.09 rad off, enough to start duplicate landmarks and lock the
filter onto a rotated map (docs/fastslam.md).

So a scan waits until /odom has reached its stamp and gets the pose
interpolated between the /odom messages either side of it (exact when one is
stamped like the scan). It stops waiting when the odometry has stopped: no
/odom came since the previous scan and the newest is more than timeout_ns
older than this one (a backlog of /odom still arriving is no reason: its
stamps lag the scans by up to the queue's length). And at most max_waiting
scans wait: odometry that never catches up (stamped late, too slow) releases
the oldest with what there is. With no /odom at all yet nothing is waited for.
"""
import bisect
import collections
from typing import Any, NamedTuple

import numpy as np

from nao_fastslam.geometry import wrap_angle


class PairedScan(NamedTuple):
    """A scan ready for the filter: its stamp, what the caller attached to it, and the odometry at that stamp."""

    stamp_ns: int
    scan: Any
    odom_stamp_ns: int | None  # the scan's stamp when interpolated; None: no odometry received yet
    odom_pose: np.ndarray | None  # [x, y, yaw] in the odom frame


class OdometryPairing:
    """Recent /odom poses and the scans waiting for them; odometry() and scan() return the scans now ready."""

    def __init__(self, capacity: int, timeout_ns: int, max_waiting: int):
        self.timeout_ns = timeout_ns
        self.max_waiting = max_waiting
        self._stamps = collections.deque(maxlen=capacity)
        self._poses = collections.deque(maxlen=capacity)
        self._waiting = collections.deque()  # (stamp_ns, scan), stamps increasing
        self._odometry_since_scan = False

    def odometry(self, stamp_ns: int, pose) -> list:
        """Record an /odom pose (stamps must increase) and release the scans it reaches."""
        self._stamps.append(stamp_ns)
        self._poses.append(np.asarray(pose, dtype=float))
        self._odometry_since_scan = True
        return self._release(self._reached())

    def scan(self, stamp_ns: int, scan) -> list:
        """Queue a scan (stamps must increase); released at once if /odom has reached it, has stopped or never came."""
        self._waiting.append((stamp_ns, scan))
        stopped = not self._stamps or (not self._odometry_since_scan
                                       and stamp_ns - self._stamps[-1] > self.timeout_ns)
        self._odometry_since_scan = False
        if stopped:
            return self._release(len(self._waiting))
        return self._release(max(self._reached(), len(self._waiting) - self.max_waiting))

    def clear(self) -> None:
        """Forget all odometry and drop the waiting scans (after the clock jumped back)."""
        self._stamps.clear()
        self._poses.clear()
        self._waiting.clear()
        self._odometry_since_scan = False

    def pose_at(self, stamp_ns: int):
        """(stamp, pose) of the odometry at stamp_ns, or None without any.

        Interpolated linearly in time between the poses either side; else the
        newest before it; else, for a stamp older than every pose kept, the
        oldest.
        """
        if not self._stamps:
            return None
        after = bisect.bisect_left(self._stamps, stamp_ns)
        if after == len(self._stamps):
            return self._stamps[-1], self._poses[-1]
        if after == 0 or self._stamps[after] == stamp_ns:
            return self._stamps[after], self._poses[after]
        before_ns, after_ns = self._stamps[after - 1], self._stamps[after]
        fraction = (stamp_ns - before_ns) / (after_ns - before_ns)
        return stamp_ns, interpolate_pose(self._poses[after - 1], self._poses[after], fraction)

    def _reached(self) -> int:
        """How many of the waiting scans (the oldest first) the newest odometry has reached."""
        newest = self._stamps[-1]
        return sum(1 for stamp_ns, _ in self._waiting if stamp_ns <= newest)

    def _release(self, count: int) -> list:
        released = []
        for _ in range(count):
            stamp_ns, scan = self._waiting.popleft()
            paired = self.pose_at(stamp_ns)
            released.append(PairedScan(stamp_ns, scan, *(paired if paired is not None else (None, None))))
        return released


def interpolate_pose(start, end, fraction: float) -> np.ndarray:
    """The pose `fraction` of the way from start to end [x, y, yaw]: linear, the heading along the shorter turn."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    step = end - start
    step[2] = wrap_angle(step[2])
    pose = start + fraction * step
    pose[2] = wrap_angle(pose[2])
    return pose
