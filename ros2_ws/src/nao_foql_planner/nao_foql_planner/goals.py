"""The one goal rule of the graph (DESIGN.md): what a goal on /goal_pose must be before the robot pursues it.

foql_planner is the only node that reads /goal_pose. It applies this rule and
publishes the goal it accepts on /foql/goal; the monitor, the controller and
bringup follow /foql/goal only. So every node pursues the same goal, a
rejected goal reaches none of them, and the previous goal stays in force
everywhere.

A goal is accepted when
- its frame is `map`, or `odom` or `base_link`, which the planner turns into
  `map` with FastSLAM's map->odom correction or pose (there is no tf2 here);
  any other frame, the empty one included, is refused: a goal in an unknown
  frame would be a guess;
- every number of its pose is finite;
- it lies within `max_distance_m` of the robot (of the map origin, the start
  pose, while no pose is known): a goal 1e9 m away is a typo, not a mission;
- it lies farther than the safe distance from every known obstacle point:
  a goal in the danger area cannot be reached without touching something.
A goal within `duplicate_tolerance_m` of the goal in force is the same goal
arriving twice (a second publisher, a re-sent latched message): it changes
nothing, in particular it does not cancel the plan being followed.
"""
import math
from dataclasses import dataclass

import numpy as np

from nao_foql_planner.validation import require_positive

GOAL_FRAMES = ('map', 'odom', 'base_link')


class GoalRejected(ValueError):
    """A goal that must not be pursued; the message says why, for the one log line."""


@dataclass(frozen=True)
class GoalRules:
    max_distance_m: float = 20.0
    safe_distance_m: float = 0.35
    duplicate_tolerance_m: float = 0.01

    def __post_init__(self):
        require_positive(self, ('max_distance_m', 'safe_distance_m', 'duplicate_tolerance_m'))


def compose(pose, point):
    """A point given in a frame whose pose in map is (x, y, yaw) -> the point in map."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([x + c * point[0] - s * point[1], y + s * point[0] + c * point[1]])


def goal_in_map(frame_id, position, orientation, robot_pose=None, odom_in_map=None):
    """The goal's (x, y) in map, from its frame, position (x, y, z) and quaternion (x, y, z, w).

    robot_pose: FastSLAM's pose (x, y, yaw) in map, for base_link goals; odom_in_map: the pose of
    odom in map (the map->odom correction), for odom goals. Raises GoalRejected.
    """
    numbers = list(position) + list(orientation)
    if not all(math.isfinite(value) for value in numbers):
        raise GoalRejected(f'its pose has a non-finite value: position {tuple(position)}, '
                           f'orientation {tuple(orientation)}')
    if frame_id not in GOAL_FRAMES:
        shown = f'"{frame_id}"' if frame_id else 'empty'
        raise GoalRejected(f'its frame_id is {shown}; give it in "map" (or "odom", "base_link")')
    point = np.array(position[:2], dtype=float)
    if frame_id == 'map':
        return point
    reference, what = (robot_pose, 'no /slam/pose yet') if frame_id == 'base_link' else \
        (odom_in_map, 'no /slam/map_to_odom yet')
    if reference is None:
        raise GoalRejected(f'it is in frame "{frame_id}" and there is {what} to turn it into "map"')
    return compose(reference, point)


def check_goal(goal_xy, robot_xy, obstacle_distance, rules: GoalRules):
    """Raise GoalRejected unless the map-frame goal may be pursued (see the module docstring).

    robot_xy: the robot's position in map, None while unknown (the start pose, the origin, is used);
    obstacle_distance: distance from the goal to the nearest known obstacle point (inf if none).
    """
    origin = np.zeros(2) if robot_xy is None else np.asarray(robot_xy, dtype=float)
    distance = float(np.hypot(*(np.asarray(goal_xy, dtype=float) - origin)))
    if not distance <= rules.max_distance_m:
        where = 'the robot' if robot_xy is not None else 'the start pose (no robot pose yet)'
        raise GoalRejected(f'it lies {distance:.6g} m from {where}, farther than max_goal_distance_m '
                           f'({rules.max_distance_m:g} m)')
    if obstacle_distance <= rules.safe_distance_m:
        raise GoalRejected(f'it lies {obstacle_distance:.2f} m from a known obstacle, inside the danger area '
                           f'(safe distance {rules.safe_distance_m:g} m)')


def same_goal(goal_xy, current_xy, rules: GoalRules) -> bool:
    """Whether goal_xy is the goal in force arriving again."""
    return current_xy is not None and float(np.hypot(*(np.asarray(goal_xy) - current_xy))) <= \
        rules.duplicate_tolerance_m
