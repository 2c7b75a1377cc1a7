"""The shared scenario format: shipped files, validation errors, 2-D geometry."""
import math

import numpy as np
import pytest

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
    for name in names:
        scenario = load_scenario(name)
        assert scenario.name == name
        assert scenario.source.name == f'{name}.yaml'
        distance = math.hypot(scenario.goal[0] - scenario.start.x, scenario.goal[1] - scenario.start.y)
        assert 0 < distance <= 5.0
        assert scenario.expected == ('unreachable' if name == 'enclosed_goal' else 'reached')
        for obstacle in scenario.obstacles:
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
