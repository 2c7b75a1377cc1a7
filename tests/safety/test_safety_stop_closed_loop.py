"""safety_stop between a velocity source and nao_sim: walking at full speed into a wall stops short of it.

The test is the velocity source: one 0.16 m/s forward command per 0.1 s of sim
time (driven by /clock, as the controller is), straight at a wall, with no
planner. The true distance from the robot's centre to the wall (from
/sim/ground_truth) must never fall below stop_distance_m, at real time and as
fast as the simulator can run.
"""
import math
import pathlib

import pytest
import yaml
from geometry_msgs.msg import Twist
from nao_foql_msgs.msg import SafetyStatus
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

REPO = pathlib.Path(__file__).resolve().parents[2]
SIM_PARAMS = REPO / 'ros2_ws/src/nao_foql_sim/config/nao_sim.yaml'
SAFETY_PARAMS = REPO / 'ros2_ws/src/nao_safety/config/safety_stop.yaml'
WALL_X, WALL_DEPTH, WALL_WIDTH = 0.8, 0.1, 1.0     # a box across the course; its face at x = 0.75
STOP_DISTANCE = 0.22
COMMAND_PERIOD = 0.1
WALK = 0.16


def wall_scenario(path):
    path.write_text(yaml.safe_dump({
        'name': 'wall_ahead',
        'description': 'a wall across the course 0.75 m ahead, nothing else',
        'start': {'x': 0.0, 'y': 0.0, 'yaw': 0.0},
        'goal': {'x': 2.0, 'y': 0.0},
        'obstacles': [{'shape': 'box', 'x': WALL_X, 'y': 0.0, 'size': [WALL_DEPTH, WALL_WIDTH, 0.8],
                       'landmark': False}],
        'landmarks': [],
        'motion_noise_q': 0.0,
    }))
    return path


def distance_to_wall(x, y):
    dx = max(abs(x - WALL_X) - WALL_DEPTH / 2, 0.0)
    dy = max(abs(y) - WALL_WIDTH / 2, 0.0)
    return math.hypot(dx, dy)


def seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def walk_forward(ros_graph, scenario, real_time_factor, on_truth):
    """nao_sim on `scenario` and safety_stop, with the test as the velocity source: WALK forward once per
    COMMAND_PERIOD of sim time, from the first /clock on. Returns (the latest sim time, as a one-element
    list, and the /safety_stop/state messages); on_truth gets every /sim/ground_truth."""
    ros_graph.start_module('nao_sim', 'nao_foql_sim.sim_node', '--ros-args', '--params-file', str(SIM_PARAMS),
                           '-p', f'scenario:={scenario}', '-p', f'real_time_factor:={real_time_factor}')
    ros_graph.start_module('safety_stop', 'nao_safety.safety_stop_node', '--ros-args', '--params-file',
                           str(SAFETY_PARAMS), '-p', 'use_sim_time:=true')
    node = ros_graph.node
    controller = node.create_publisher(Twist, '/cmd_vel_nav', 10)
    command = Twist()
    command.linear.x = WALK
    next_command, sim_time = [0.0], [0.0]

    def on_clock(msg):
        sim_time[0] = seconds(msg.clock)
        if sim_time[0] >= next_command[0]:
            controller.publish(command)
            next_command[0] = sim_time[0] + COMMAND_PERIOD - 1e-6

    node.create_subscription(Clock, '/clock', on_clock, 10)
    node.create_subscription(Odometry, '/sim/ground_truth', on_truth, 10)
    states = ros_graph.subscribe('/safety_stop/state', SafetyStatus)
    ros_graph.spin_until(lambda: controller.get_subscription_count() > 0, 30.0, 'safety_stop on /cmd_vel_nav')
    ros_graph.wait_for_subscriber('/cmd_vel', 30.0)
    return sim_time, states


@pytest.mark.slow
@pytest.mark.parametrize('real_time_factor', [1.0, 0.0])
def test_walking_into_a_wall_stops_at_least_stop_distance_from_it(ros_graph, tmp_path, real_time_factor):
    distances = []
    sim_time, states = walk_forward(ros_graph, wall_scenario(tmp_path / 'wall_ahead.yaml'), real_time_factor,
                                    lambda m: distances.append(distance_to_wall(m.pose.pose.position.x,
                                                                                m.pose.pose.position.y)))

    ros_graph.spin_until(lambda: any(s.reason == 'obstacle' for s in states), 120.0, 'the safety stop')
    stopped_at = sim_time[0]
    ros_graph.spin_until(lambda: sim_time[0] > stopped_at + 2.0, 60.0, '2 s of sim time after the stop')

    closest = min(distances)
    print(f'real_time_factor {real_time_factor}: closest {closest:.3f} m, final {distances[-1]:.3f} m')
    assert closest >= STOP_DISTANCE
    assert distances[-1] <= STOP_DISTANCE + WALK * 0.3 + 0.02    # stopped by the zone, not long before it
    assert states[-1].stopped and states[-1].reason == 'obstacle'


@pytest.mark.slow
def test_a_body_crossing_in_front_of_a_walking_robot_stops_it_and_the_way_clear_releases_it(ros_graph, tmp_path):
    """Issue 12: a 0.15 m-radius body crosses the course 0.8 m ahead at 0.3 m/s (the simulator moves it from
    the robot's first step). The robot walking at 0.16 m/s is stopped for an obstacle, released once the body
    has passed, and walks on; it never moves into the body."""
    scenario = tmp_path / 'crossing.yaml'
    scenario.write_text(yaml.safe_dump({
        'name': 'crossing', 'start': {'x': 0.0, 'y': 0.0, 'yaw': 0.0}, 'goal': {'x': 2.0, 'y': 0.0},
        'obstacles': [{'shape': 'cylinder', 'radius': 0.15, 'height': 0.8, 'landmark': False,
                       'motion': {'waypoints': [[0.8, -1.0], [0.8, 3.0]], 'speed': 0.3, 'mode': 'pingpong',
                                  'start_delay': 0.0}}],
        'landmarks': [], 'motion_noise_q': 0.0}))
    xs = []
    _, states = walk_forward(ros_graph, scenario, 0.0, lambda m: xs.append(m.pose.pose.position.x))
    from nao_foql_msgs.msg import SimStatus
    statuses = ros_graph.subscribe('/sim/status', SimStatus)
    ros_graph.spin_until(lambda: any(s.stopped and s.reason == 'obstacle' for s in states), 120.0,
                         'the stop as the body crosses in front')
    stopped = next(k for k, s in enumerate(states) if s.stopped and s.reason == 'obstacle')
    ros_graph.spin_until(lambda: any(not s.stopped for s in states[stopped:]), 120.0,
                         'the release once the body has passed')
    at_release = xs[-1]
    ros_graph.spin_until(lambda: xs[-1] > at_release + 0.1, 60.0, 'walking on after the release')
    ros_graph.spin_until(lambda: statuses, 10.0, '/sim/status')
    assert statuses[-1].collisions == 0  # the robot never moved into the body (it may have been brushed standing)
