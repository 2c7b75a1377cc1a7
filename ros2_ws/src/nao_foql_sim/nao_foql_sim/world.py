"""The pybullet world of a scenario: floor, obstacles, landmark poles and the NAO model.

Headless (DIRECT) by default; gui=True opens the pybullet window. Gravity is
off and the world is never stepped physically: the robot is posed
kinematically (base reset and all joints in one call), which is what makes the
simulator fast and a biped unable to fall over (PLATFORM.md). Moving
obstacles are kinematic too: static bodies (mass 0) that `move_obstacles(t)`
places where their motion (motion.py) has them at sim time t, with
resetBasePositionAndOrientation, so no contact ever pushes them and the laser's
ray casts see them where they are.
"""
from math import cos, sin
import os
import sys

import numpy as np
import pybullet

from nao_foql_sim.robot_model import BASE_LINK, JOINT_NAMES, link_offset, urdf_path

MODELS = ('primitive', 'qibullet')
TORSO_HEIGHT_M = float(link_offset('torso')[2, 3])

QIBULLET_HELP = (
    "model 'qibullet' needs the optional qibullet package and its NAO meshes, which come under "
    "SoftBank's licence: run `pip install qibullet`, then load a NAO once interactively "
    "(python -c \"import pybullet, qibullet; pybullet.connect(pybullet.DIRECT); "
    "qibullet.NaoVirtual().loadRobot([0, 0, 0.36], [0, 0, 0, 1])\") to accept the licence and "
    "install the meshes. Without it use model 'primitive'."
)

OBSTACLE_COLOUR = (0.75, 0.3, 0.25, 1.0)
MOVING_OBSTACLE_COLOUR = (0.55, 0.25, 0.75, 1.0)
LANDMARK_OBSTACLE_COLOUR = (0.85, 0.55, 0.15, 1.0)
POLE_COLOUR = (0.2, 0.4, 0.85, 1.0)
PATH_COLOUR = (0.1, 0.7, 0.2)
LANDMARK_MARK_COLOUR = (0.9, 0.1, 0.6)
GOAL_COLOUR = (0.1, 0.1, 0.1)


def _yaw_quaternion(yaw: float):
    return (0.0, 0.0, sin(yaw / 2.0), cos(yaw / 2.0))


class World:
    """Owns a pybullet client with one scenario built in it."""

    def __init__(self, scenario, gui: bool = False, model: str = 'primitive'):
        if model not in MODELS:
            raise ValueError(f'model must be one of {MODELS}, got {model!r}')
        self.gui = bool(gui)
        if self.gui and sys.platform.startswith('linux') and not os.environ.get('DISPLAY'):
            # pybullet's GUI ends the whole process when it finds no X server.
            raise RuntimeError('gui=True needs an X display (DISPLAY is not set); use gui=False to run headless')
        self.client = pybullet.connect(pybullet.GUI if self.gui else pybullet.DIRECT)
        if self.client < 0:
            raise RuntimeError('pybullet could not connect to a physics server')
        try:
            pybullet.setGravity(0.0, 0.0, 0.0, physicsClientId=self.client)
            self._add_floor()
            self.obstacle_ids = tuple(self._add_obstacle(obstacle) for obstacle in scenario.obstacles)
            self.moving = tuple((body, obstacle) for body, obstacle in zip(self.obstacle_ids, scenario.obstacles)
                                if obstacle.moving)
            """(pybullet body id, Obstacle) of each moving obstacle, in scenario order."""
            self.pole_ids = tuple(self._add_pole(pole) for pole in scenario.landmarks)
            self.robot_id, self._root_in_base = (self._load_qibullet() if model == 'qibullet'
                                                 else self._load_primitive())
            self._joint_indices = self._find_joints()
            inertial = pybullet.getDynamicsInfo(self.robot_id, -1, physicsClientId=self.client)
            self._root_inertial_position = np.array(inertial[3])
            self._root_inertial_orientation = inertial[4]
            self._debug_items = {}
            self._set_up_view(scenario)
        except BaseException:
            pybullet.disconnect(self.client)
            raise

    @property
    def collidable_ids(self) -> tuple:
        """Bodies the robot can collide with: obstacles and landmark poles."""
        return self.obstacle_ids + self.pole_ids

    def _add_floor(self) -> None:
        visual = pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=[10.0, 10.0, 0.005],
                                            rgbaColor=[0.92, 0.92, 0.88, 1.0], physicsClientId=self.client)
        pybullet.createMultiBody(0.0, -1, visual, basePosition=[0.0, 0.0, -0.005], physicsClientId=self.client)

    def _add_static(self, geometry: int, size: dict, height: float, x: float, y: float, yaw: float, colour) -> int:
        collision_size = dict(size, height=height) if geometry == pybullet.GEOM_CYLINDER else size
        visual_size = dict(size, length=height) if geometry == pybullet.GEOM_CYLINDER else size
        collision = pybullet.createCollisionShape(geometry, **collision_size, physicsClientId=self.client)
        visual = pybullet.createVisualShape(geometry, **visual_size, rgbaColor=colour, physicsClientId=self.client)
        return pybullet.createMultiBody(0.0, collision, visual, basePosition=[x, y, height / 2.0],
                                        baseOrientation=_yaw_quaternion(yaw), physicsClientId=self.client)

    def _add_obstacle(self, obstacle) -> int:
        colour = (MOVING_OBSTACLE_COLOUR if obstacle.moving else
                  LANDMARK_OBSTACLE_COLOUR if obstacle.landmark else OBSTACLE_COLOUR)
        if obstacle.shape == 'cylinder':
            return self._add_static(pybullet.GEOM_CYLINDER, {'radius': obstacle.radius}, obstacle.height,
                                    obstacle.x, obstacle.y, obstacle.yaw, colour)
        if obstacle.shape == 'box':
            sx, sy, sz = obstacle.size
            return self._add_static(pybullet.GEOM_BOX, {'halfExtents': [sx / 2.0, sy / 2.0, sz / 2.0]}, sz,
                                    obstacle.x, obstacle.y, obstacle.yaw, colour)
        raise ValueError(f"obstacle shape must be 'cylinder' or 'box', got {obstacle.shape!r}")

    def _add_pole(self, pole) -> int:
        return self._add_static(pybullet.GEOM_CYLINDER, {'radius': pole.radius}, pole.height,
                                pole.x, pole.y, 0.0, POLE_COLOUR)

    def _load_primitive(self):
        body = pybullet.loadURDF(str(urdf_path()), useFixedBase=True, physicsClientId=self.client)
        return body, np.zeros(3)

    def _load_qibullet(self):
        """Load qibullet's NAO meshes; return its body and its root link's origin in base_link."""
        try:
            from qibullet import NaoVirtual
        except ImportError as error:
            raise RuntimeError(QIBULLET_HELP) from error
        nao = NaoVirtual()
        nao.loadRobot([0.0, 0.0, TORSO_HEIGHT_M], [0.0, 0.0, 0.0, 1.0], physicsClientId=self.client)
        body = nao.getRobotModel()
        root_name = pybullet.getBodyInfo(body, physicsClientId=self.client)[0].decode()
        if root_name == BASE_LINK:
            return body, np.zeros(3)
        if root_name == 'torso':
            return body, np.array([0.0, 0.0, TORSO_HEIGHT_M])
        raise RuntimeError(f"qibullet's NAO has root link {root_name!r}, expected 'torso' or {BASE_LINK!r}")

    def _find_joints(self) -> list:
        index_by_name = {}
        for index in range(pybullet.getNumJoints(self.robot_id, physicsClientId=self.client)):
            info = pybullet.getJointInfo(self.robot_id, index, physicsClientId=self.client)
            index_by_name[info[1].decode()] = index
        missing = [name for name in JOINT_NAMES if name not in index_by_name]
        if missing:
            raise RuntimeError(f'the robot model lacks the NAO joints {missing}')
        return [index_by_name[name] for name in JOINT_NAMES]

    def move_obstacles(self, t: float) -> None:
        """Place every moving obstacle where its motion has it at sim time t (yaw unchanged)."""
        for body, obstacle in self.moving:
            x, y = obstacle.motion.position(t)
            pybullet.resetBasePositionAndOrientation(body, [float(x), float(y), obstacle.height / 2.0],
                                                     _yaw_quaternion(obstacle.yaw), physicsClientId=self.client)

    def set_robot_state(self, x: float, y: float, yaw: float, joint_positions) -> None:
        """Pose base_link at (x, y, yaw) on the floor and set the joints (JOINT_NAMES order)."""
        c, s = cos(yaw), sin(yaw)
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        root_position = np.array([x, y, 0.0]) + rotation @ self._root_in_base
        yaw_quaternion = _yaw_quaternion(yaw)
        # pybullet places a base by its centre of mass (PLATFORM.md).
        com_position, com_orientation = pybullet.multiplyTransforms(
            root_position.tolist(), yaw_quaternion, self._root_inertial_position.tolist(),
            self._root_inertial_orientation)
        pybullet.resetBasePositionAndOrientation(self.robot_id, com_position, com_orientation,
                                                 physicsClientId=self.client)
        pybullet.resetJointStatesMultiDof(self.robot_id, self._joint_indices,
                                          [[float(angle)] for angle in joint_positions],
                                          physicsClientId=self.client)

    def joint_positions(self) -> np.ndarray:
        """Joint angles as pybullet holds them (JOINT_NAMES order)."""
        states = pybullet.getJointStates(self.robot_id, self._joint_indices, physicsClientId=self.client)
        return np.array([state[0] for state in states])

    def _set_up_view(self, scenario) -> None:
        """Camera over the course and the goal marked (pybullet ignores debug drawing in DIRECT mode)."""
        pybullet.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0, physicsClientId=self.client)
        start, goal = scenario.start, scenario.goal
        centre = [(start.x + goal[0]) / 2.0, (start.y + goal[1]) / 2.0, 0.0]
        span = max(1.5, float(np.hypot(goal[0] - start.x, goal[1] - start.y)))
        pybullet.resetDebugVisualizerCamera(1.2 * span, 0.0, -55.0, centre, physicsClientId=self.client)
        self.draw_markers('goal', [goal], GOAL_COLOUR)

    def _replace_drawing(self, kind: str, segments, colour, width: float) -> None:
        for item in self._debug_items.pop(kind, ()):
            pybullet.removeUserDebugItem(item, physicsClientId=self.client)
        self._debug_items[kind] = [
            pybullet.addUserDebugLine(start, end, colour, lineWidth=width, physicsClientId=self.client)
            for start, end in segments]

    def draw_path(self, points_xy, colour=PATH_COLOUR, height: float = 0.01) -> None:
        """Show a planned path (sequence of (x, y) in the world frame) in the GUI; replaces the last one."""
        points = [[float(x), float(y), height] for x, y in points_xy]
        self._replace_drawing('path', zip(points[:-1], points[1:]), colour, 3.0)

    def draw_markers(self, kind: str, points_xy, colour=LANDMARK_MARK_COLOUR, size: float = 0.05,
                     height: float = 0.01) -> None:
        """Show crosses at (x, y) points (e.g. estimated landmarks) in the GUI; replaces the last set of that kind."""
        segments = []
        for x, y in points_xy:
            segments.append(([x - size, y - size, height], [x + size, y + size, height]))
            segments.append(([x - size, y + size, height], [x + size, y - size, height]))
        self._replace_drawing(kind, segments, colour, 2.0)

    def close(self) -> None:
        if pybullet.isConnected(self.client):
            pybullet.disconnect(self.client)
