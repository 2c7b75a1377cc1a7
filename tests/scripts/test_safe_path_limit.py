"""The bench's time-to-goal limit: the shortest path that keeps the clearance, against geometry done by hand."""
import math

import numpy as np
import pytest
import yaml

from nao_foql_sim.scenario import load_scenario
from safe_path_limit import path_length, shortest_safe_path, time_limit_s


def scenario_file(tmp_path, obstacles):
    path = tmp_path / 'room.yaml'
    path.write_text(yaml.safe_dump({'name': 'room', 'start': {'x': 0.0, 'y': 0.0}, 'goal': {'x': 2.0, 'y': 0.0},
                                    'obstacles': obstacles}))
    return load_scenario(path)


def test_a_clear_room_gives_the_straight_line(tmp_path):
    room = scenario_file(tmp_path, [{'shape': 'cylinder', 'x': 1.0, 'y': 2.0, 'radius': 0.1, 'height': 0.5, 'landmark': False}])
    length, seconds = time_limit_s(room)
    assert length == pytest.approx(2.0, abs=1e-9)
    assert seconds == pytest.approx(2.0 / 0.16)


def test_a_pole_on_the_course_gives_tangent_arc_tangent(tmp_path):
    """Round a disc of radius 0.1 + 0.3 at 1 m: 2 sqrt(1 - 0.4^2) + 0.4 (pi - 2 acos 0.4) = 2.1622 m."""
    room = scenario_file(tmp_path, [{'shape': 'cylinder', 'x': 1.0, 'y': 0.0, 'radius': 0.1, 'height': 0.5, 'landmark': False}])
    exact = 2 * math.sqrt(1 - 0.4 ** 2) + 0.4 * (math.pi - 2 * math.acos(0.4))
    path = shortest_safe_path(room, clearance=0.3)
    assert path_length(path) == pytest.approx(exact, rel=0.005)
    assert path_length(path) >= exact - 1e-3   # never shorter than the truth: every sample keeps 0.3 m
    dense = np.vstack([np.linspace(a, b, 50) for a, b in zip(path[:-1], path[1:])])
    assert room.clearance(dense).min() >= 0.3 - 1e-6


def test_a_wall_round_the_goal_leaves_no_safe_path_and_a_wall_with_ends_is_walked_round(tmp_path):
    assert time_limit_s(load_scenario('enclosed_goal')) == (None, None)
    room = scenario_file(tmp_path, [{'shape': 'box', 'x': 1.0, 'y': 0.0, 'size': [0.1, 2.0, 0.5], 'yaw': 0.0,
                                     'landmark': False}])
    length, _ = time_limit_s(room)
    # Round an end of the wall (x 0.95..1.05, y -1..1) at 0.3 m.
    assert 2 * math.hypot(1.0, 1.3) < length < 3.5  # it must pass over (1, 1.3)


def test_the_paper_scenario_limit_is_near_the_issue_figure():
    length, seconds = time_limit_s(load_scenario('paper_two_obstacles'))
    assert 2.10 < length < 2.17  # issue 15: 2.16 m on a 1 cm grid, before pulling the path tight
    assert seconds == pytest.approx(length / 0.16)
