"""Collision events between the robot and the obstacles, and the closest approach seen.

The robot is moved kinematically and never pushed back, so contact is found by
a closest-point query (pybullet getClosestPoints) rather than by physics. A
collision is counted when the robot comes within contact_margin of an obstacle
it was not already touching, so a long scrape counts once.

Each collision has one of two kinds, decided once, at the step the contact
starts (`collision_kind`):
- ROBOT_MOVING: the robot moved into something. Every contact with a static
  obstacle or pole (or a moving one waiting), and every contact with a moving
  obstacle while the robot closes on the contact point faster than
  STANDING_SPEED_M_S or turns faster than STANDING_TURN_RAD_S (a turn sweeps
  the arms). Only these count against the navigation (SimStatus.collisions).
- HIT_STANDING: a moving obstacle moved into the robot while the robot stood
  still or gave way: its true body velocity over the step that ends at the
  contact has at most STANDING_SPEED_M_S toward the contact point (standing,
  backing away, or walking across it) and it turns at most
  STANDING_TURN_RAD_S (SimStatus.collisions_hit_standing).
Why the velocity toward the contact and not the speed: a robot backing away at
0.1 m/s from a person walking into it at 0.3 m/s (the oncoming scenario) did
not move into anything, and counting its retreat against it would reward
standing still over giving way. The thresholds leave room for a robot creeping
at a few mm/s, not for a walking one (NAO walks at up to 0.16 m/s).
"""
from math import cos, hypot, inf, isfinite, sin

import pybullet

ROBOT_MOVING = 'robot_moving'
HIT_STANDING = 'hit_standing'
STANDING_SPEED_M_S = 0.02
STANDING_TURN_RAD_S = 0.1


def collision_kind(robot_velocity, obstacle_velocity=None, toward=(1.0, 0.0)) -> str:
    """Kind of a contact that starts now.

    robot_velocity: the robot's true body velocity (vx, vy, wz) in base_link over the step that ends at the
    contact; obstacle_velocity: the touched obstacle's (vx, vy) now, None for a static obstacle or pole;
    toward: the base_link unit vector from the robot to the contact point.
    """
    vx, vy, wz = robot_velocity
    approach = vx * toward[0] + vy * toward[1]
    giving_way = approach <= STANDING_SPEED_M_S and abs(wz) <= STANDING_TURN_RAD_S
    obstacle_moving = obstacle_velocity is not None and hypot(*obstacle_velocity) > 0.0
    return HIT_STANDING if giving_way and obstacle_moving else ROBOT_MOVING


class CollisionMonitor:
    """Counts contact events between one robot body and a set of obstacle bodies, by kind."""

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
        self.reset()

    def update(self, robot_velocity=(0.0, 0.0, 0.0), obstacle_velocities=None, robot_yaw=0.0) -> int:
        """Check the current configuration; return the number of contacts that started now.

        robot_velocity: the robot's true body velocity (vx, vy, wz) in base_link over the step that led here,
        robot_yaw its true heading in the world (to turn a contact's direction into base_link);
        obstacle_velocities: {body id: (vx, vy)} of the moving obstacles now (absent: static).
        min_clearance tracks the smallest robot-to-obstacle surface distance seen
        (negative: penetration); it stays inf while nothing came within clearance_range.
        """
        obstacle_velocities = obstacle_velocities or {}
        touching = {}               # obstacle id -> base_link unit vector from the robot to the contact
        for obstacle_id in self._obstacle_ids:
            points = pybullet.getClosestPoints(self._robot_id, obstacle_id, self.clearance_range,
                                               physicsClientId=self._client)
            if not points:
                continue
            closest = min(points, key=lambda point: point[8])
            self.min_clearance = min(self.min_clearance, closest[8])
            if closest[8] <= self.contact_margin:
                # contactNormalOnB points from the obstacle (B) to the robot (A)
                nx, ny = -closest[7][0], -closest[7][1]
                c, s = cos(robot_yaw), sin(robot_yaw)
                touching[obstacle_id] = (c * nx + s * ny, -s * nx + c * ny)
        started = touching.keys() - self.touching
        for obstacle_id in started:
            kind = collision_kind(robot_velocity, obstacle_velocities.get(obstacle_id), touching[obstacle_id])
            self.counts[kind] += 1
            self.events.append((obstacle_id, kind))
        self.touching = frozenset(touching)
        return len(started)

    @property
    def count(self) -> int:
        """Contacts the robot moved into (ROBOT_MOVING): the ones that count against the navigation."""
        return self.counts[ROBOT_MOVING]

    @property
    def hit_standing_count(self) -> int:
        """Contacts of a moving obstacle with the robot standing still (HIT_STANDING)."""
        return self.counts[HIT_STANDING]

    def reset(self) -> None:
        self.counts = {ROBOT_MOVING: 0, HIT_STANDING: 0}
        self.events: list = []      # (body id, kind) of every contact that started, in order
        self.min_clearance = inf
        self.touching = frozenset()
