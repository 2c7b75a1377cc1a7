"""Scenarios built in code for the simulator tests (the shipped files are tested with scenario.py)."""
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
