"""The shared scenario format: shipped files, validation errors, 2-D geometry."""
import dataclasses
import math

import numpy as np
import pytest

from nao_foql_sim.motion import Motion
from nao_foql_sim.scenario import (ROBOT_FOOTPRINT_RADIUS_M, Obstacle, Pole, Pose2D, Scenario, ScenarioError,
                                   load_scenario, shipped_scenarios)

VALID = """\
name: test_room
start: {x: 0.0, y: 0.0}
goal: {x: 2.0, y: 0.0}
obstacles:
  - {shape: cylinder, x: 1.0, y: 0.0, radius: 0.1, height: 0.6, landmark: true}
  - {shape: box, x: 1.0, y: 0.8, size: [0.2, 0.4, 0.5], yaw: 0.5, landmark: false}
landmarks:
  - {x: 1.0, y: -1.0, radius: 0.04}
"""


MOVING_SCENARIOS = ('person_crossing', 'oncoming', 'patrol', 'paper_with_walker')


def write(tmp_path, text):
    path = tmp_path / 'room.yaml'
    path.write_text(text)
    return path


def scene(obstacles=(), landmarks=()):
    return Scenario(name='t', start=Pose2D(0, 0), goal=(3.0, 0.0), obstacles=tuple(obstacles),
                    landmarks=tuple(landmarks), motion_noise_q=0.0)


def test_shipped_scenarios_load():
    names = shipped_scenarios()
    assert {'paper_two_obstacles', 'narrow_passage', 'cluttered_room', 'long_course', 'facing_away',
            'enclosed_goal', 'wall_gap', 'low_obstacles'} <= set(names)
    assert set(MOVING_SCENARIOS) <= set(names)
    for name in names:
        scenario = load_scenario(name)
        assert scenario.name == name
        assert scenario.source.name == f'{name}.yaml'
        distance = math.hypot(scenario.goal[0] - scenario.start.x, scenario.goal[1] - scenario.start.y)
        assert 0 < distance <= 5.0
        assert scenario.expected == ('unreachable' if name == 'enclosed_goal' else 'reached')
        assert bool(scenario.moving_obstacles) == (name in MOVING_SCENARIOS)
        for obstacle in scenario.obstacles:
            assert not (obstacle.moving and obstacle.landmark)
            across = 2 * obstacle.radius if obstacle.shape == 'cylinder' else max(obstacle.size[:2])
            assert across <= 0.3 or not obstacle.landmark  # FastSLAM's poles are narrow; walls are no landmarks


def test_paper_scenario_matches_the_paper():
    scenario = load_scenario('paper_two_obstacles')
    assert (scenario.start.x, scenario.start.y) == (0.0, 0.0) and scenario.goal == (2.0, 0.0)
    assert len(scenario.obstacles) == 2 and all(o.landmark for o in scenario.obstacles)
    assert len(scenario.landmarks) == 1
    course = np.column_stack([np.arange(0.0, 0.3, 0.01), np.zeros(30)])
    first = np.flatnonzero(scenario.clearance(course) <= 0.35)[0]
    assert course[first, 0] == pytest.approx(0.2)


def test_defaults_and_box_height(tmp_path):
    scenario = load_scenario(write(tmp_path, VALID))
    assert scenario.start == Pose2D(0.0, 0.0, 0.0)
    assert scenario.motion_noise_q == 0.02
    assert scenario.obstacles[1].height == 0.5 and scenario.obstacles[1].yaw == 0.5
    assert scenario.landmarks[0] == Pole(1.0, -1.0, 0.04, 1.0)


@pytest.mark.parametrize('old, new, field', [
    ('name: test_room', 'name: test_room\ncolour: red', "'colour'"),
    ('radius: 0.1, height: 0.6', 'radius: 0.1, height: 0.6, mass: 2', "'obstacles[0].mass'"),
    ('goal: {x: 2.0, y: 0.0}', 'goal: {x: 2.0}', "'goal.y'"),
    ('radius: 0.1,', 'radius: "wide",', "'obstacles[0].radius'"),
    ('radius: 0.1,', 'radius: -0.1,', "'obstacles[0].radius'"),
    ('size: [0.2, 0.4, 0.5]', 'size: [0.2, 0.4]', "'obstacles[1].size'"),
    ('size: [0.2, 0.4, 0.5]', 'size: [0.2, -0.4, 0.5]', "'obstacles[1].size[1]'"),
    ('x: 1.0, y: 0.0, radius', 'x: .nan, y: 0.0, radius', "'obstacles[0].x'"),
    ('x: 1.0, y: 0.0, radius', 'x: .inf, y: 0.0, radius', "'obstacles[0].x'"),
    ('landmark: true', 'landmark: 1', "'obstacles[0].landmark'"),
    ('shape: cylinder', 'shape: cone', "'obstacles[0].shape'"),
    ('start: {x: 0.0, y: 0.0}', 'start: {x: true, y: 0.0}', "'start.x'"),
    ('x: 1.0, y: 0.0, radius', 'x: 0.1, y: 0.0, radius', "'obstacles[0]'"),
    ('{x: 1.0, y: -1.0, radius: 0.04}', '{x: 2.0, y: 0.1, radius: 0.04}', "'landmarks[0]'"),
    ('name: test_room', 'name: test_room\nexpected: maybe', "'expected'"),
])
def test_validation_names_file_and_field(tmp_path, old, new, field):
    assert old in VALID
    path = write(tmp_path, VALID.replace(old, new))
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    assert str(path) in str(error.value) and field in str(error.value)


def test_overlap_error_quotes_the_footprint(tmp_path):
    path = write(tmp_path, VALID.replace('x: 1.0, y: 0.0, radius', 'x: 1.9, y: 0.0, radius'))
    with pytest.raises(ScenarioError, match='goal') as error:
        load_scenario(path)
    assert str(ROBOT_FOOTPRINT_RADIUS_M) in str(error.value)


def test_unknown_name_lists_the_shipped_ones(tmp_path):
    with pytest.raises(ScenarioError, match='paper_two_obstacles'):
        load_scenario('no_such_room')
    with pytest.raises(ScenarioError, match='not valid YAML'):
        load_scenario(write(tmp_path, 'name: [unclosed'))
    with pytest.raises(ScenarioError, match='mapping'):
        load_scenario(write(tmp_path, '- just a list'))


def test_clearance_of_cylinder_and_rotated_box():
    cylinder = Obstacle('cylinder', 1.0, 0.0, 0.6, True, radius=0.1)
    box = Obstacle('box', 0.0, 2.0, 0.6, True, size=(0.4, 0.2, 0.6), yaw=math.pi / 2)
    scenario = scene([cylinder, box])
    points = np.array([[1.0, 0.5], [1.0, 0.0], [0.0, 2.5], [0.3, 2.0], [0.0, 2.0]])
    # the rotated box spans 0.2 m along x and 0.4 m along y
    assert scenario.clearance(points) == pytest.approx([0.4, -0.1, 0.3, 0.2, -0.1])
    assert scenario.clearance(np.array([[1.0, 0.3]]))[0] == pytest.approx(0.2)


def test_surface_points_lie_on_the_surfaces():
    scenario = scene([Obstacle('cylinder', 1.0, 0.0, 0.6, True, radius=0.1),
                      Obstacle('box', 0.0, 2.0, 0.6, True, size=(0.4, 0.2, 0.6), yaw=0.3)],
                     [Pole(-1.0, -1.0, 0.05)])
    points = scenario.surface_points(0.01)
    assert np.abs(scenario.clearance(points)).max() < 1e-9
    assert len(points) >= (2 * math.pi * 0.15 + 1.2) / 0.01
    with pytest.raises(ValueError, match='spacing'):
        scenario.surface_points(0.0)


def test_ray_ranges_hit_known_surfaces():
    scenario = scene([Obstacle('cylinder', 1.0, 0.0, 0.6, True, radius=0.1),
                      Obstacle('box', 0.0, 2.0, 0.6, True, size=(0.4, 0.2, 0.6), yaw=math.pi / 2)])
    angles = np.array([0.0, math.pi / 2, math.pi, math.atan2(0.05, 1.0)])
    ranges = scenario.ray_ranges((0.0, 0.0), angles, 5.6)
    assert ranges[0] == pytest.approx(0.9)
    assert ranges[1] == pytest.approx(1.8)
    assert ranges[2] == math.inf
    foot = 1.0 / math.hypot(1.0, 0.05)  # distance along the ray to the point nearest the centre
    offset = 0.05 * foot  # distance of the centre from the ray
    assert ranges[3] == pytest.approx(foot - math.sqrt(0.1 ** 2 - offset ** 2))
    assert scenario.ray_ranges((0.0, 0.0), angles[:1], 0.5)[0] == math.inf


def test_clearance_rejects_bad_points():
    scenario = scene([Obstacle('cylinder', 1.0, 0.0, 0.6, True, radius=0.1)])
    with pytest.raises(ValueError, match='shape'):
        scenario.clearance(np.zeros((3, 3)))
    with pytest.raises(ValueError, match='finite'):
        scenario.clearance(np.array([[np.nan, 0.0]]))


MOVING = VALID.replace('landmarks:\n', """\
  - {shape: cylinder, radius: 0.25, height: 1.7,
     motion: {waypoints: [[1.5, -1.5], [1.5, 1.5]], speed: 0.3, mode: pingpong, start_delay: 4.0}}
landmarks:
""")


def test_moving_obstacle_parses_and_is_no_landmark(tmp_path):
    scenario = load_scenario(write(tmp_path, MOVING))
    walker = scenario.obstacles[2]
    assert walker.moving and not walker.landmark and (walker.x, walker.y) == (1.5, -1.5)
    assert walker.motion.waypoints == ((1.5, -1.5), (1.5, 1.5))
    assert (walker.motion.speed, walker.motion.mode, walker.motion.start_delay) == (0.3, 'pingpong', 4.0)
    assert scenario.moving_obstacles == (walker,)
    assert not any(o.moving for o in scenario.obstacles[:2])
    box = load_scenario(write(tmp_path, MOVING.replace(
        'shape: cylinder, radius: 0.25, height: 1.7,', 'shape: box, size: [0.3, 0.5, 1.0], yaw: 0.3, landmark: false,')))
    assert box.obstacles[2].moving and box.obstacles[2].yaw == 0.3
    default_delay = load_scenario(write(tmp_path, MOVING.replace(', start_delay: 4.0', '')))
    assert default_delay.obstacles[2].motion.start_delay == 0.0


@pytest.mark.parametrize('old, new, field', [
    ('speed: 0.3', 'speed: 1.5000001', "'obstacles[2].motion.speed'"),
    ('speed: 0.3', 'speed: 0', "'obstacles[2].motion.speed'"),
    ('speed: 0.3', 'speed: -0.3', "'obstacles[2].motion.speed'"),
    ('speed: 0.3', 'speed: fast', "'obstacles[2].motion.speed'"),
    ('speed: 0.3, ', '', "'obstacles[2].motion.speed'"),
    ('[[1.5, -1.5], [1.5, 1.5]]', '[[1.5, -1.5]]', "'obstacles[2].motion.waypoints'"),
    ('[[1.5, -1.5], [1.5, 1.5]]', '[]', "'obstacles[2].motion.waypoints'"),
    ('[[1.5, -1.5], [1.5, 1.5]]', '[[1.5, -1.5], [1.5, -1.5]]', "'obstacles[2].motion.waypoints'"),
    ('[[1.5, -1.5], [1.5, 1.5]]', '[[1.5, -1.5], [1.5]]', "'obstacles[2].motion.waypoints[1]'"),
    ('[[1.5, -1.5], [1.5, 1.5]]', '[[1.5, -1.5], [1.5, .nan]]', "'obstacles[2].motion.waypoints[1][1]'"),
    ('mode: pingpong', 'mode: once', "'obstacles[2].motion.mode'"),
    ('start_delay: 4.0', 'start_delay: -0.5', "'obstacles[2].motion.start_delay'"),
    ('start_delay: 4.0', 'start_delay: 4.0, phase: 1', "'obstacles[2].motion.phase'"),
    ('motion: {', 'landmark: true, motion: {', "'obstacles[2].landmark'"),
    ('motion: {', 'x: 1.5, motion: {', "'obstacles[2].x'"),
    ('{waypoints: [[1.5, -1.5], [1.5, 1.5]], speed: 0.3, mode: pingpong, start_delay: 4.0}', '[1, 2]',
     "'obstacles[2].motion'"),
    # a waypoint whose obstacle overlaps the goal's (2, 0) or the start's footprint
    ('[[1.5, -1.5], [1.5, 1.5]]', '[[1.5, -1.5], [2.2, 0.0]]', "'obstacles[2].motion.waypoints[1]'"),
    ('[[1.5, -1.5], [1.5, 1.5]]', '[[0.3, 0.0], [1.5, 1.5]]', "'obstacles[2].motion.waypoints[0]'"),
])
def test_motion_validation_names_file_and_field(tmp_path, old, new, field):
    assert old in MOVING
    path = write(tmp_path, MOVING.replace(old, new))
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    assert str(path) in str(error.value) and field in str(error.value)


def test_motion_thresholds(tmp_path):
    """Speed 1.5 m/s is accepted, 1.5000001 refused; a waypoint 0.15 m (the footprint) from the goal is
    accepted, a hair closer refused; a route through the start is allowed (only waypoints are checked)."""
    assert load_scenario(write(tmp_path, MOVING.replace('speed: 0.3', 'speed: 1.5'))).obstacles[2].motion.speed == 1.5
    with pytest.raises(ScenarioError, match=r"motion.speed.*1.5000001.*<= 1.5 m/s"):
        load_scenario(write(tmp_path, MOVING.replace('speed: 0.3', 'speed: 1.5000001')))
    edge = 2.4       # the first x (float) whose surface is the footprint radius from the goal (2, 0)
    while abs(edge - 2.0) - 0.25 < ROBOT_FOOTPRINT_RADIUS_M:
        edge = math.nextafter(edge, 3.0)
    assert edge - 2.4 < 1e-12
    load_scenario(write(tmp_path, MOVING.replace('[1.5, 1.5]]', f'[{edge!r}, 0.0]]')))
    with pytest.raises(ScenarioError, match=r"waypoints\[1\].*goal.*0\.15"):
        load_scenario(write(tmp_path, MOVING.replace('[1.5, 1.5]]', f'[{edge - 1e-7!r}, 0.0]]')))
    through_start = load_scenario(write(tmp_path, MOVING.replace('[[1.5, -1.5], [1.5, 1.5]]', '[[0.0, -1.0], [0.0, 1.0]]')))
    assert through_start.clearance(np.array([[0.0, 0.0]]), t=4.0 + 1.0 / 0.3)[0] == pytest.approx(-0.25)


def walker_room():
    walker = Obstacle('cylinder', 1.0, -1.0, 1.7, False, radius=0.25,
                      motion=Motion(((1.0, -1.0), (1.0, 1.0)), speed=0.5, mode='pingpong', start_delay=2.0))
    box = Obstacle('box', 3.0, 0.0, 1.0, False, size=(0.2, 0.4, 1.0),
                   motion=Motion(((3.0, 0.0), (3.0, 2.0)), speed=1.0, mode='loop'))
    return scene([Obstacle('cylinder', -1.0, 0.0, 0.6, True, radius=0.1), walker, box])


def test_clearance_at_a_time_and_per_point():
    room = walker_room()
    origin = np.array([[1.0, 0.0]])
    assert room.clearance(origin)[0] == pytest.approx(0.75)          # default t = 0: at waypoint 0
    assert room.clearance(origin, t=0.0)[0] == pytest.approx(0.75)
    assert room.clearance(origin, t=2.0)[0] == pytest.approx(0.75)   # still waiting
    assert room.clearance(origin, t=4.0)[0] == pytest.approx(-0.25)  # centre on the point
    assert room.clearance(origin, t=6.0)[0] == pytest.approx(0.75)   # at waypoint 1
    path = np.array([[1.0, 0.0], [1.0, 0.0], [3.0, 0.5]])
    np.testing.assert_allclose(room.clearance(path, t=np.array([0.0, 4.0, 0.5])), [0.75, -0.25, -0.1])
    with pytest.raises(ValueError, match='shape'):
        room.clearance(path, t=np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match='finite'):
        room.clearance(path, t=math.nan)


def test_ray_ranges_and_surface_points_at_a_time():
    room = walker_room()
    ahead = np.array([0.0])
    assert room.ray_ranges((0.0, 0.0), ahead, 5.6)[0] == pytest.approx(2.9)       # the box at t = 0
    assert room.ray_ranges((0.0, 0.0), ahead, 5.6, t=4.0)[0] == pytest.approx(0.75)  # the walker on the ray
    assert room.ray_ranges((0.0, 0.0), ahead, 5.6, t=2.0)[0] == math.inf   # the box walked off, the walker waits
    assert room.ray_ranges((0.0, 1.5), ahead, 5.6, t=1.5)[0] == pytest.approx(2.9)  # the box at y = 1.5
    points = room.surface_points(0.01, t=4.0)
    assert np.abs(room.clearance(points, t=4.0)).max() < 1e-9
    assert np.abs(room.clearance(points, t=0.0)).max() > 0.5
    with pytest.raises(ValueError, match='t must be'):
        room.ray_ranges((0.0, 0.0), ahead, 5.6, t=np.array([1.0, 2.0]))


@pytest.mark.parametrize('name', MOVING_SCENARIOS)
def test_shipped_moving_obstacles_keep_off_the_goal_and_the_room(name):
    """Over 120 s of their clock the moving bodies never come within the planner's safe distance (0.35 m)
    of the goal, nor touch a static obstacle or pole (kinematic bodies would pass through them)."""
    scenario = load_scenario(name)
    static = dataclasses.replace(scenario, obstacles=tuple(o for o in scenario.obstacles if not o.moving))
    times = np.arange(0.0, 120.0, 0.05)
    for obstacle in scenario.moving_obstacles:
        alone = dataclasses.replace(scenario, obstacles=(obstacle,), landmarks=())
        goal_gap = alone.clearance(np.tile(scenario.goal, (len(times), 1)), t=times)
        assert goal_gap.min() > 0.35, (obstacle, goal_gap.min())
        reach = obstacle.radius if obstacle.shape == 'cylinder' else math.hypot(*obstacle.size[:2]) / 2
        assert static.clearance(obstacle.motion.position(times)).min() > reach, obstacle
