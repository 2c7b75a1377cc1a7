"""Collision events between the robot and the obstacles, and the closest approach seen.

The robot is moved kinematically and never pushed back, so contact is found by
a closest-point query (pybullet getClosestPoints) rather than by physics. A
collision is counted when the robot comes within contact_margin of an obstacle
it was not already touching, so a long scrape counts once.
"""
from math import inf, isfinite

import pybullet


class CollisionMonitor:
    """Counts contact events between one robot body and a set of obstacle bodies."""

    def __init__(self, client: int, robot_id: int, obstacle_ids, contact_margin: float = 0.005,
                 clearance_range: float = 1.0):
        if not (isfinite(contact_margin) and contact_margin >= 0.0):
            raise ValueError(f'contact_margin must be a finite number >= 0, got {contact_margin!r}')
        if not (isfinite(clearance_range) and clearance_range >= contact_margin):
            raise ValueError(f'clearance_range must be finite and >= contact_margin ({contact_margin!r}), '
                             f'got {clearance_range!r}')
        self._client = client
        self._robot_id = robot_id
        self._obstacle_ids = tuple(obstacle_ids)
        self.contact_margin = contact_margin
        self.clearance_range = clearance_range
        self.count = 0
        self.min_clearance = inf
        self.touching: frozenset = frozenset()

    def update(self) -> int:
        """Check the current configuration; return the number of contacts that started now.

        min_clearance tracks the smallest robot-to-obstacle surface distance seen
        (negative: penetration); it stays inf while nothing came within clearance_range.
        """
        touching = set()
        for obstacle_id in self._obstacle_ids:
            points = pybullet.getClosestPoints(self._robot_id, obstacle_id, self.clearance_range,
                                               physicsClientId=self._client)
            if not points:
                continue
            distance = min(point[8] for point in points)
            self.min_clearance = min(self.min_clearance, distance)
            if distance <= self.contact_margin:
                touching.add(obstacle_id)
        started = len(touching - self.touching)
        self.count += started
        self.touching = frozenset(touching)
        return started

    def reset(self) -> None:
        self.count = 0
        self.min_clearance = inf
        self.touching = frozenset()
