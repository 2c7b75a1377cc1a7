"""Scenarios built in code for the simulator tests (the shipped files are tested with scenario.py)."""
from nao_foql_sim.motion import Motion
from nao_foql_sim.scenario import Obstacle, Pole, Pose2D, Scenario


def make_scenario(obstacles=(), landmarks=(), start=Pose2D(0.0, 0.0, 0.0), goal=(2.0, 0.0), motion_noise_q=0.02):
    return Scenario(name='test', start=start, goal=goal, obstacles=tuple(obstacles), landmarks=tuple(landmarks),
                    motion_noise_q=motion_noise_q)


def cylinder(x, y, radius=0.05, height=1.0, landmark=True):
    return Obstacle(shape='cylinder', x=x, y=y, height=height, landmark=landmark, radius=radius)


def box(x, y, size=(0.1, 0.2, 1.0), yaw=0.0, landmark=False):
    return Obstacle(shape='box', x=x, y=y, height=size[2], landmark=landmark, size=tuple(size), yaw=yaw)


def pole(x, y, radius=0.04, height=1.0):
    return Pole(x=x, y=y, radius=radius, height=height)


def walker(waypoints, speed=0.3, mode='pingpong', start_delay=0.0, radius=0.25, height=1.7):
    """A moving cylinder (a person) starting at waypoints[0]."""
    waypoints = tuple(tuple(map(float, point)) for point in waypoints)
    return Obstacle(shape='cylinder', x=waypoints[0][0], y=waypoints[0][1], height=height, landmark=False,
                    radius=radius, motion=Motion(waypoints, speed, mode, start_delay))


def moving_box(waypoints, size=(0.3, 0.5, 1.0), yaw=0.0, speed=0.3, mode='loop', start_delay=0.0):
    waypoints = tuple(tuple(map(float, point)) for point in waypoints)
    return Obstacle(shape='box', x=waypoints[0][0], y=waypoints[0][1], height=size[2], landmark=False,
                    size=tuple(size), yaw=yaw, motion=Motion(waypoints, speed, mode, start_delay))
