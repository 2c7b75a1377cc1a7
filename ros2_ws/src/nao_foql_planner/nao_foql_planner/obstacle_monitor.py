"""Obstacle monitor: when must avoidance start (paper section 3.3, d_ro <= 0.35 m), and is the plan still safe?

The monitor owns the local obstacle map (local_map.py): each scan marks its
returns and clears the free space along its beams, so the map holds what the
robot has seen near it (far sides seen later included) in bounded memory. The
monitor decides on the map's points, which are exact laser returns: this
scan's and the ones seen before that are still there. The alert carries them
and the planner builds its board from them, so trigger and plan see the same
obstacles (deciding on this scan's returns alone, the robot triggered 0.328 m
from the cylinder's nearest return while returns seen a moment earlier lay
within the planner's safe distance, and every plan began in the danger area).

d_ro is the smallest distance from the robot's centre (base_link) to a map
point. A single noisy beam must not start a plan, so a trigger needs at least
`min_beams` points inside the trigger distance (as Nav2's Collision Monitor
counts points in a polygon). Only points ahead count, "ahead" meaning toward
the goal (else along the heading): an obstacle already passed, seen sideways by
the 240 degree laser, needs no avoidance.

States, one goal at a time (the goal in force on /foql/goal):
- walking: the robot walks the straight line to the goal. A return ahead
  triggers within the trigger distance; one already reported in an alert
  (a "known" cell of the map) only within the safe distance, so the robot
  rejoining its course next to the obstacle it just avoided does not start
  another plan.
- awaiting_plan: an alert was raised; no new one until its path arrives. If
  none has come after `plan_timeout_s` (the alert was lost, or the planner
  found no safe path for now: a person standing in the only gap), the alert is
  raised again with the map's points as they are then, so the planner plans
  on what has moved since.
- following: an avoidance path is followed. A new obstacle (points not known)
  ahead triggers at the trigger distance, as when walking: on a long course the
  avoidance of one obstacle leads toward the next, and waiting for the safe
  distance started every such plan inside the danger area. Known points (the
  obstacle being avoided, whose edge the path follows at the safe distance)
  do not trigger; the path itself does when at least `min_beams` map points lie
  closer than `path_clearance` to the rest of it: the board was built from
  what was seen then, and what is seen now says the path is no longer safe.
  At the path's end: walking.
- holding: the goal is unreachable (the planner said so); nothing triggers.
Moving returns (those the local map saw move into free space, issue 12) stand
apart in walking and following: they neither trigger, nor invalidate the path,
nor go into an alert; in the way ahead they make the robot yield (stand, no
alert) until the way has been clear of them for yield_release_s, unless
standing would leave the robot in a tracked body's way and walking on gets it
out (_walk_out). A tracked body closer than stand_hit_m to the robot, from any
side, makes it stand, walking out included, until near_release_s after the
last scan that found one so near, and so does a blind scan (_too_near), and walking on predicted to
come within stand_hit_m of a body behind or beside it that standing keeps clear of (_walking_into). A plan round where a
person is now leads into where they will be (docs/planner.md).
A new goal resets everything to walking and forgets which cells were known,
so no state left from the old goal can blind the monitor.
"""
import collections
import math
from dataclasses import dataclass

import numpy as np

from nao_foql_planner.moving_bodies import BodyTracker, predicted_clearance
from nao_foql_planner.smoothing import polyline_distances, rest_of_path
from nao_foql_planner.validation import require_positive

WALKING, AWAITING_PLAN, FOLLOWING, HOLDING = 'walking', 'awaiting_plan', 'following', 'holding'


@dataclass(frozen=True)
class MonitorConfig:
    trigger_distance: float = 0.35   # d_ro threshold [m] (paper)
    safe_distance: float = 0.3       # danger radius [m] (paper); known obstacles trigger inside it when walking
    min_beams: int = 3               # map points needed inside the trigger distance (or violating the path)
    sector_half_angle: float = math.radians(90.0)  # points within this angle of the goal direction count
    perception_radius: float = 1.5   # map points within this range go into the alert [m]
    same_obstacle_radius: float = 0.15  # a return this close to a reported cell is a known obstacle [m]
    path_clearance: float = 0.30     # map points closer than this to the rest of the path invalidate it [m]
    path_end_tolerance: float = 0.15  # the path is finished when the robot is this close to its end [m]
    plan_timeout_s: float = 2.0      # an alert unanswered this long is raised again, with the map as it is then [s]
    min_replan_interval_s: float = 0.5  # a new alert (a replan) waits this long after the last one [s]
    moved_in_scans: int = 30         # a return that moved into seen free space is a moving one this many scans
    moving_apart_m: float = 0.15     # ... unless an older return lies this close to it (a static object's far side)
    yield_distance_m: float = 0.8    # moving returns near the route's next this many metres make the robot yield
    yield_corridor_m: float = 0.45   # ... when closer to it than this [m]
    approach_corridor_m: float = 0.8  # ... or closer than this and coming closer: a body at 0.3 m/s needs 1.2 s
                                      # from there to be within 0.45 m, and the robot stops before its lane [m]
    approach_window_s: float = 0.3   # coming closer: nearer than this long ago by approach_margin_m [s]
    approach_margin_m: float = 0.03  # (a walker at 0.3 m/s: 0.09 m in the window; return noise about 0.01 m)
    yield_min_points: int = 5        # ... and at least this many (a static room's far sides gave up to 4)
    yield_release_s: float = 0.5     # the robot walks on once the way has been clear of them this long [s]
    prediction_horizon_s: float = 6.0  # tracked bodies are predicted this far ahead at constant velocity [s]
    min_body_speed_m_s: float = 0.1  # slower bodies are not predicted (nor let the robot walk out of a yield)
    walk_on_speed_m_s: float = 0.12  # walking on, as predicted (the controller walks at up to 0.16 m/s) [m/s]
    stand_hit_m: float = 0.3         # standing is unsafe when a body's returns are predicted this near the
                                     # robot's centre (its footprint, 0.15 m, and 0.15 m to spare), and the
                                     # robot stands while one is this near now (_too_near) [m]
    near_release_s: float = 1.5      # ... and until this long after the last scan that found one so near, or
                                     # was blind: a body lost from view there is behind the robot or around
                                     # its laser (docs/planner.md) [s]
    blind_usable_fraction: float = 0.5  # a scan with fewer of its beams a return or free is blind (the safety
                                        # stop's min_valid_fraction): the laser may be inside a body
    walk_out_gain_m: float = 0.15    # ... and walking on is chosen when it keeps this much more than standing [m]
    laser_x: float = 0.0             # base_link -> laser offset [m, m, rad]
    laser_y: float = 0.0
    laser_yaw: float = 0.0

    def __post_init__(self):
        require_positive(self, ('trigger_distance', 'safe_distance', 'perception_radius', 'same_obstacle_radius',
                                'path_clearance', 'path_end_tolerance', 'plan_timeout_s', 'min_replan_interval_s',
                                'yield_distance_m', 'yield_corridor_m', 'yield_release_s', 'moving_apart_m',
                                'approach_corridor_m', 'approach_window_s', 'approach_margin_m',
                                'prediction_horizon_s', 'min_body_speed_m_s', 'walk_on_speed_m_s', 'stand_hit_m',
                                'walk_out_gain_m', 'near_release_s'))
        if not (0.0 <= self.blind_usable_fraction <= 1.0):
            raise ValueError(f'blind_usable_fraction must lie in [0, 1], got {self.blind_usable_fraction!r}')
        if self.safe_distance > self.trigger_distance:
            raise ValueError(f'safe_distance ({self.safe_distance}) must not exceed trigger_distance '
                             f'({self.trigger_distance})')
        if self.approach_corridor_m < self.yield_corridor_m:
            raise ValueError(f'approach_corridor_m ({self.approach_corridor_m}) must be >= yield_corridor_m '
                             f'({self.yield_corridor_m})')
        if self.perception_radius < self.trigger_distance:
            raise ValueError(f'perception_radius ({self.perception_radius}) must be >= trigger_distance '
                             f'({self.trigger_distance})')
        for name in ('min_beams', 'moved_in_scans', 'yield_min_points'):
            value = getattr(self, name)
            if isinstance(value, bool) or not (isinstance(value, int) and value >= 1):
                raise ValueError(f'{name} must be an integer >= 1, got {value!r}')
        if not (0.0 < self.sector_half_angle <= math.pi):
            raise ValueError(f'sector_half_angle must be in (0, pi] rad, got {self.sector_half_angle!r}')
        for name in ('laser_x', 'laser_y', 'laser_yaw'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'{name} must be finite, got {getattr(self, name)!r}')

    def laser_pose(self, pose):
        """The laser's pose (x, y, yaw) in map for a robot pose (x, y, yaw) in map."""
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        return (x + c * self.laser_x - s * self.laser_y, y + s * self.laser_x + c * self.laser_y,
                yaw + self.laser_yaw)


@dataclass
class Yield:
    points_in_way: int        # moving returns in the way ahead
    closest_m: float          # the nearest of them to the robot [m]
    reason: str
    yielding: bool = True     # False: the robot walks on (out of a moving body's way, ObstacleMonitor.walking_out)


def route_ahead(route, robot_xy, length):
    """The first `length` metres of the route from the robot's foot on it (a polyline)."""
    rest = rest_of_path(route, robot_xy)
    steps = np.hypot(*np.diff(rest, axis=0).T)
    ends = np.cumsum(steps)
    keep = int(np.searchsorted(ends, length))        # segments wholly within length: 0 .. keep - 1
    if keep >= len(steps):
        return rest
    cut = rest[keep] + (rest[keep + 1] - rest[keep]) * ((length - (ends[keep] - steps[keep])) / steps[keep])
    return np.vstack([rest[:keep + 1], cut])


def beyond_foot(points, ahead):
    """For each point: does it lie beyond the robot's foot on its route, ahead = route_ahead(...) (at least two
    points), rather than beside or behind it?"""
    return (np.asarray(points) - ahead[0]) @ (ahead[1] - ahead[0]) > 0.0


def positions_along(polyline, distances):
    """Points at the given distances along a polyline from its start (its end beyond its length)."""
    ends = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(polyline, axis=0).T))])
    return np.column_stack([np.interp(distances, ends, polyline[:, 0]), np.interp(distances, ends, polyline[:, 1])])


PREDICTION_STEP_S = 0.25
"""The time step of the predictions [s]: a body at 0.35 m/s moves 0.09 m in it."""


@dataclass
class Alert:
    d_ro: float               # min distance to any map point ahead [m]
    beams_in_range: int       # map points ahead inside the threshold, or violating the path
    obstacle_points: np.ndarray  # (N, 2) map frame: the local map's points within perception_radius
    reason: str               # what triggered, for the log line


class ObstacleMonitor:
    """Decides, scan by scan, whether to raise an obstacle alert; `local_map` is the map it owns."""

    def __init__(self, local_map, config=MonitorConfig()):
        self.config = config
        self.map = local_map
        self.state = WALKING
        self._path = np.empty((0, 2))
        self._alert_time = None     # the alert awaiting its plan
        self._last_alert_t = None   # the last alert raised for the goal in force (the replan cap)
        self.deferred = None        # why the last update raised no alert although it would have (replan cap)
        self.yielding = None        # Yield while moving returns are in the way ahead, else None
        self._in_way = None         # (t, Yield) of the last scan that found them in the way
        self._near = None           # (t, Yield) of the last scan that found a body at arm's length (_too_near),
                                    # or walking on predicted into one (_walking_into); kept across goals: a
                                    # new goal does not move the body
        self._gaps = collections.deque()  # (t, gap): how near moving returns came to the way ahead, recently
        self.bodies = BodyTracker()       # the moving returns as bodies, with velocities
        self.walking_out = None     # why the robot walks on although moving returns are in its way, else None

    def new_goal(self):
        """A new goal is in force: forget the plan, the alert awaited and which obstacles were known."""
        self.state = WALKING
        self._path = np.empty((0, 2))
        self._alert_time = self._last_alert_t = None
        self._in_way = self.walking_out = None
        self._gaps.clear()
        self.map.clear_reported()

    def hold(self):
        """The goal was given up: nothing to avoid until a new goal."""
        self.state = HOLDING
        self._path = np.empty((0, 2))

    def path_received(self, path_xy):
        """The planner's answer: follow the avoidance path, or (empty) walk the straight line."""
        if self.state == HOLDING:
            return
        self._path = np.asarray(path_xy, dtype=float).reshape(-1, 2)
        self.state = FOLLOWING if len(self._path) else WALKING
        self._alert_time = None

    def pose_update(self, robot_xy) -> bool:
        """True when this pose finishes the avoidance path being followed."""
        if self.state == FOLLOWING and math.dist(robot_xy, self._path[-1]) <= self.config.path_end_tolerance:
            self.state = WALKING
            self._path = np.empty((0, 2))
            return True
        return False

    def moving_in_window(self):
        """The moving returns anywhere in the map's window, by update's rule (moved_in_scans, moving_apart_m):
        the planner leaves them out of its goal checks, as update leaves them out of alerts (a person walking
        past the goal does not put it in a danger area for good)."""
        return self.map.moved_in_window(self.config.moved_in_scans, self.config.moving_apart_m)

    def _path_reach(self, robot_xy):
        """How far from the robot the rest of the path's clearance reaches (0 without a path)."""
        if self.state != FOLLOWING or not len(self._path):
            return 0.0
        rest = rest_of_path(self._path, robot_xy)
        return float(np.linalg.norm(rest - robot_xy, axis=1).max()) + self.config.path_clearance

    def _path_violations(self, robot_xy, reach, moving):
        """Map points (the moving ones aside) within path_clearance of the path from the robot's foot on it
        on (segments, not waypoints: a smoothed path's segments are long); reach from _path_reach."""
        if not len(self._path):
            return 0
        points = self.map.occupied_points(robot_xy, reach)
        if len(moving) and len(points):
            points = points[~_rows_in(points, moving)]
        if not len(points):
            return 0
        rest = rest_of_path(self._path, robot_xy)
        return int(np.count_nonzero(polyline_distances(points, rest) < self.config.path_clearance))

    def route(self, robot_xy, goal_xy):
        """What the robot walks from here: the avoidance path, then the straight line to the goal."""
        goal = np.asarray(goal_xy, dtype=float).reshape(1, 2)
        if self.state == FOLLOWING and len(self._path):
            return np.vstack([self._path, goal])
        return np.vstack([np.asarray(robot_xy, dtype=float).reshape(1, 2), goal])

    def _yield(self, robot_xy, goal_xy, moving, t):
        """A Yield if at least yield_min_points moving returns lie ahead (beyond the robot's foot on its route:
        something behind or beside it is not in its way) within yield_corridor_m of the route's next
        yield_distance_m, or within approach_corridor_m while coming closer (the gap, the yield_min_points-th
        smallest distance, fell by approach_margin_m over approach_window_s). A body walking away from the way,
        or along it at a distance, is let be: yielding to every body near the way kept the robot standing for
        good on patrol."""
        config = self.config
        gap, distances = math.inf, np.full(len(moving), math.inf)
        ahead = (route_ahead(self.route(robot_xy, goal_xy), robot_xy, config.yield_distance_m)
                 if goal_xy is not None and len(moving) else np.empty((0, 2)))
        if len(ahead) >= 2:
            beyond = beyond_foot(moving, ahead)
            distances[beyond] = polyline_distances(moving[beyond], ahead)
            if np.count_nonzero(beyond) >= config.yield_min_points:
                gap = float(np.partition(distances, config.yield_min_points - 1)[config.yield_min_points - 1])
        # the reference: the newest gap at least approach_window_s old
        while len(self._gaps) > 1 and self._gaps[1][0] <= t - config.approach_window_s:
            self._gaps.popleft()
        earlier = self._gaps[0] if self._gaps and self._gaps[0][0] <= t - config.approach_window_s else None
        approaching = earlier is not None and gap < earlier[1] - config.approach_margin_m
        self._gaps.append((t, gap))
        corridor = config.approach_corridor_m if approaching else config.yield_corridor_m
        if not gap < corridor:
            return None
        in_way = distances < corridor
        count = int(np.count_nonzero(in_way))
        closest = float(np.hypot(*(moving[in_way] - robot_xy).T).min())
        how = 'coming closer, ' if approaching else ''
        return Yield(count, closest, f'{count} moving returns {how}within {corridor:g} m of the next '
                                     f'{config.yield_distance_m:g} m of the route (nearest {closest:.2f} m): '
                                     f'standing until they have passed')

    def _predicted_clearances(self, bodies, robot_xy, goal_xy, t):
        """(standing, walking on): the smallest distance between the robot's centre and the bodies' returns
        carried along at constant velocity over prediction_horizon_s, the robot standing where it is, or
        walking its route at walk_on_speed_m_s."""
        config = self.config
        times = np.arange(0.0, config.prediction_horizon_s + PREDICTION_STEP_S / 2, PREDICTION_STEP_S)
        standing = predicted_clearance(bodies, np.repeat(robot_xy[None, :], len(times), axis=0), times, t)
        ahead = route_ahead(self.route(robot_xy, goal_xy), robot_xy, config.walk_on_speed_m_s * times[-1])
        walking = predicted_clearance(bodies, positions_along(ahead, config.walk_on_speed_m_s * times), times, t)
        return standing, walking

    def _walk_out(self, robot_xy, goal_xy, in_way, t, was_walking_out):
        """A Yield that lets the robot walk on (yielding False; why, in its reason) when standing for in_way
        would leave it in a moving body's way: with every body seen now tracked with a velocity and one of them
        moving (min_body_speed_m_s), and the bodies carried along at constant velocity over
        prediction_horizon_s, standing lets one come within stand_hit_m of the robot's centre and walking on
        along the route keeps walk_out_gain_m more than standing (once walking out: no less). Else None: stand.
        Standing in a patrol's lane, the robot was swept by its box and its cylinder 7 times in one run,
        advancing a little between passes."""
        config = self.config
        bodies = [body for body in self.bodies.bodies if body.last_seen == t]
        if (goal_xy is None or not bodies or any(body.velocity is None for body in bodies)
                or all(math.hypot(*body.velocity) < config.min_body_speed_m_s for body in bodies)):
            return None
        standing, walking = self._predicted_clearances(bodies, robot_xy, goal_xy, t)
        if standing >= config.stand_hit_m:
            return None
        gain = 0.0 if was_walking_out else config.walk_out_gain_m
        if walking < standing + gain:
            return None
        return Yield(in_way.points_in_way, in_way.closest_m,
                     f'walking out of a moving body\'s way: standing, it is predicted {standing:.2f} m from the '
                     f'robot (stand_hit_m = {config.stand_hit_m:g} m), walking on {walking:.2f} m', yielding=False)

    def _walking_into(self, robot_xy, goal_xy, t):
        """A Yield (stand) when walking on along the route is predicted to bring the robot within stand_hit_m
        of a tracked moving body behind its foot on the route (centroid; velocity known, at least
        min_body_speed_m_s) and standing keeps walk_out_gain_m more: _walk_out's mirror, for what the way
        ahead (_yield) leaves be by design, a body coming at the route from beside or behind. Else None.
        In a paper_with_walker run recorded at dfcc552 the walker, turned back, came at the robot from behind
        its left shoulder at 0.3 m/s while the robot walked away at 0.13 m/s: walking on was predicted
        0.01-0.05 m from it and standing 0.15-0.20 m for a second before the walker left the laser's view,
        and the robot walked into it. Bodies ahead are the way ahead's: with them too, the robot stood 1.2 m
        before person_crossing's person (6 s of constant velocity) and then in its lane when it came back
        (docs/planner.md)."""
        config = self.config
        ahead = route_ahead(self.route(robot_xy, goal_xy), robot_xy, config.yield_distance_m) \
            if goal_xy is not None else np.empty((0, 2))
        if len(ahead) < 2:
            return None
        bodies = [body for body in self.bodies.bodies
                  if body.velocity is not None and math.hypot(*body.velocity) >= config.min_body_speed_m_s
                  and not beyond_foot(body.centroid, ahead)]
        if not bodies:
            return None
        standing, walking = self._predicted_clearances(bodies, robot_xy, goal_xy, t)
        if walking >= config.stand_hit_m or standing < walking + config.walk_out_gain_m:
            return None
        count = sum(len(body.points) for body in bodies)
        closest = min(float(np.hypot(*(body.returns_at(t) - robot_xy).T).min()) for body in bodies)
        return Yield(count, closest, f'a moving body is coming at the route from behind: walking on, it is '
                                     f'predicted {walking:.2f} m from the robot (stand_hit_m = '
                                     f'{config.stand_hit_m:g} m), standing {standing:.2f} m: standing until '
                                     f'{config.near_release_s:g} s after that has changed (near_release_s)')

    def _too_near(self, robot_xy, t):
        """A Yield while a tracked moving body's returns, carried along at its velocity to t, lie closer than
        stand_hit_m to the robot's centre, ahead, beside or behind it, while min_beams of the scan's returns lie
        inside the robot's footprint (the map keeps none of them, so nothing is tracked there), or while the
        scan is blind (fewer than blind_usable_fraction of its beams a return or free); else None. The robot
        then stands, walking out included, until near_release_s after the last such scan (update). Walking on
        next to a body it had stood for, or into one that came from behind, the robot came 0.06-0.13 m from
        paper_with_walker's walker (centre to surface) in 3 of 10 runs recorded with 450556e's navigation; with
        this rule and yield_release_s (0.5 s) as the release, 0.10-0.13 m in 4 of 10 at 88754e9, the walker
        having left through the 120 degrees behind the robot that the laser does not see, or from around the
        laser, whose every beam was then unusable for up to 2.4 s (docs/planner.md)."""
        config = self.config
        near = [body.returns_at(t) for body in self.bodies.bodies]
        distances = np.hypot(*(np.vstack(near) - robot_xy).T) if near else np.empty(0)
        closest = float(distances.min(initial=math.inf))
        if closest < config.stand_hit_m:
            count = int(np.count_nonzero(distances < config.stand_hit_m))
            return Yield(count, closest, f'{count} moving returns within {config.stand_hit_m:g} m of the robot '
                                         f'(stand_hit_m; nearest {closest:.2f} m): standing until '
                                         f'{config.near_release_s:g} s after they have moved off (near_release_s)')
        inside = self.map.latest_footprint_ranges
        if inside.size >= config.min_beams:
            nearest = float(inside.min())
            return Yield(int(inside.size), nearest,
                         f"{inside.size} returns inside the robot's footprint (nearer than the map's mark_min_range_m; "
                         f'nearest {nearest:.2f} m from the laser): something overlaps the robot, standing '
                         f'until {config.near_release_s:g} s after they have gone (near_release_s)')
        usable = self.map.latest_usable_fraction
        if usable < config.blind_usable_fraction:
            return Yield(0, math.inf, f'the scan is blind: {100.0 * usable:.0f} % of its beams a return or free '
                                      f'(blind_usable_fraction {100.0 * config.blind_usable_fraction:.0f} %), as '
                                      f'with the laser inside a body: standing until {config.near_release_s:g} s '
                                      f'after it sees again (near_release_s)')
        return None

    def update(self, pose, goal_xy, t):
        """An Alert if the map (already updated with the scan taken at t) must trigger at pose (x, y, yaw).

        Returns that moved into seen free space within the last moved_in_scans scans are moving: they
        neither trigger nor invalidate the path, nor go into an alert's points (a plan round where a person
        is now leads into where they will be); in the way ahead they make the robot yield (self.yielding),
        and no alert is raised meanwhile, until yield_release_s after the last scan that found them there,
        but an alert still unanswered after plan_timeout_s is raised again (the planner's only new board).
        One that stays put is an obstacle like any other moved_in_scans scans later."""
        config = self.config
        self.deferred = None
        self.yielding = None
        was_walking_out, self.walking_out = self.walking_out is not None, None
        if not np.all(np.isfinite(pose)):
            raise ValueError(f'pose must be finite, got {pose!r}')
        if self.state == HOLDING:
            return None
        robot_xy = np.asarray(pose[:2], dtype=float)
        path_reach = self._path_reach(robot_xy)
        # one query serves the yield, the trigger and the path check
        reach = max(config.perception_radius, config.yield_distance_m + config.approach_corridor_m, path_reach)
        moving = self.map.moved_in_points(robot_xy, reach, config.moved_in_scans, config.moving_apart_m)
        # tracked, and stood for at arm's length, while a plan is awaited too: it may take seconds
        self.bodies.update(moving[self.map.hit_by_latest_scan(moving)], t)
        too_near = self._too_near(robot_xy, t) or self._walking_into(robot_xy, goal_xy, t)
        if too_near is not None:
            self._near = (t, too_near)
        near = (too_near or self._near[1]
                if self._near is not None and 0.0 <= t - self._near[0] < config.near_release_s else None)
        unanswered = None
        if self.state == AWAITING_PLAN:
            if t - self._alert_time <= config.plan_timeout_s:
                self.yielding = near
                return None
            unanswered = t - self._alert_time
        in_way = self._yield(robot_xy, goal_xy, moving, t)
        if near is None:
            self.walking_out = (None if in_way is None else
                                self._walk_out(robot_xy, goal_xy, in_way, t, was_walking_out))
        # else at arm's length the robot stands, whatever the way ahead
        if self.walking_out is not None:
            in_way = self._in_way = None    # out of the way now, not after yield_release_s
        if in_way is not None:
            self._in_way = (t, in_way)
        if self._in_way is not None and 0.0 <= t - self._in_way[0] < config.yield_release_s:
            in_way = in_way or self._in_way[1]   # a scan or two without them is not a clear way yet
        self.yielding = near or in_way
        if self.yielding is not None and unanswered is None:
            return None   # an alert that waits for its plan is raised again all the same (a new board)
        points_map = self.map.occupied_points(pose[:2], config.perception_radius)
        if len(moving):
            points_map = points_map[~_rows_in(points_map, moving)]
        distances = np.hypot(points_map[:, 0] - pose[0], points_map[:, 1] - pose[1])
        reference = pose[2] if goal_xy is None else math.atan2(goal_xy[1] - pose[1], goal_xy[0] - pose[0])
        bearings = np.arctan2(points_map[:, 1] - pose[1], points_map[:, 0] - pose[0]) - reference
        ahead = np.abs(np.arctan2(np.sin(bearings), np.cos(bearings))) <= config.sector_half_angle
        known = self.map.is_reported(points_map, config.same_obstacle_radius)
        if self.state == FOLLOWING:
            threshold = np.where(known, -np.inf, config.trigger_distance)
        else:
            threshold = np.where(known, config.safe_distance, config.trigger_distance)
        close = int(np.count_nonzero(ahead & (distances <= threshold)))
        blocking = self._path_violations(robot_xy, path_reach, moving) if self.state == FOLLOWING else 0
        d_ro = float((distances[ahead] if ahead.any() else distances).min(initial=math.inf))
        if unanswered is not None:
            return self._raise(pose, t, Alert(d_ro=d_ro, beams_in_range=close, obstacle_points=points_map,
                                              reason=f'no plan {unanswered:.1f} s after the alert (plan_timeout_s = '
                                                     f'{config.plan_timeout_s:g} s): raised again with the map as '
                                                     f'it is now'))
        if max(close, blocking) < config.min_beams:
            return None
        if (self.state == FOLLOWING and self._last_alert_t is not None
                and 0.0 <= t - self._last_alert_t < config.min_replan_interval_s):
            # Moving obstacles can invalidate every fresh plan: at most one replan per interval, and the
            # safety stop guards the robot meanwhile.
            self.deferred = (f'a new alert {t - self._last_alert_t:.2f} s after the last one waits for '
                             f'min_replan_interval_s = {config.min_replan_interval_s:g} s')
            return None
        if self.state == FOLLOWING:
            ahead_reason = f'{close} new obstacle points ahead within {config.trigger_distance:g} m'
        else:
            ahead_reason = (f'{close} obstacle points ahead within {config.trigger_distance:g} m (known ones: '
                            f'{config.safe_distance:g} m)')
        reason = (ahead_reason if close >= config.min_beams else
                  f'{blocking} obstacle points within {config.path_clearance:g} m of the rest of the path')
        return self._raise(pose, t, Alert(d_ro=d_ro, beams_in_range=max(close, blocking), obstacle_points=points_map,
                                          reason=reason))

    def _raise(self, pose, t, alert):
        """Raise alert at t: its points become known obstacles, and the monitor awaits its plan."""
        self.map.mark_reported(pose[:2], self.config.perception_radius)
        self.state, self._path, self._alert_time, self._last_alert_t = AWAITING_PLAN, np.empty((0, 2)), t, t
        return alert


def _rows_in(points, subset):
    """For each row of points: is it one of subset's rows (both the local map's exact returns)?"""
    return np.isin(points.view(np.complex128).ravel(), subset.view(np.complex128).ravel())
