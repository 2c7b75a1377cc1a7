"""What the simulator needs to know about its NAO model, read from the URDF.

The URDF is the one place where kinematics and joint limits are written down;
this module reads them so that the walker, the laser and the nodes (for the
fixed base_link -> laser offset, DESIGN.md) never carry copies of the numbers.
"""
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
import xml.etree.ElementTree as ElementTree

import numpy as np

from nao_foql_sim.share import share_dir

BASE_LINK = 'base_link'
LASER_LINK = 'laser'

# The order of /joint_states and of every joint vector in this package:
# NAOqi's body order (head, left arm, right arm, left leg, right leg).
JOINT_NAMES = (
    'HeadYaw', 'HeadPitch',
    'LShoulderPitch', 'LShoulderRoll', 'LElbowYaw', 'LElbowRoll', 'LWristYaw', 'LHand',
    'RShoulderPitch', 'RShoulderRoll', 'RElbowYaw', 'RElbowRoll', 'RWristYaw', 'RHand',
    'LHipYawPitch', 'LHipRoll', 'LHipPitch', 'LKneePitch', 'LAnklePitch', 'LAnkleRoll',
    'RHipYawPitch', 'RHipRoll', 'RHipPitch', 'RKneePitch', 'RAnklePitch', 'RAnkleRoll',
)
JOINT_INDEX = {name: index for index, name in enumerate(JOINT_NAMES)}


@dataclass(frozen=True)
class JointLimit:
    lower: float
    upper: float
    velocity: float


def urdf_path() -> Path:
    """Path of the primitive-shape NAO H25 URDF shipped with the package."""
    return share_dir() / 'urdf' / 'nao.urdf'


@lru_cache(maxsize=None)
def _urdf_joints(path: Path) -> dict:
    root = ElementTree.parse(path).getroot()
    return {joint.get('name'): joint for joint in root.iter('joint')}


def _vector(element, attribute: str) -> np.ndarray:
    if element is None or element.get(attribute) is None:
        return np.zeros(3)
    return np.array([float(value) for value in element.get(attribute).split()])


def _rotation_from_rpy(rpy: np.ndarray) -> np.ndarray:
    roll, pitch, yaw = rpy
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def joint_limits(path: Path | None = None) -> dict[str, JointLimit]:
    """Position and velocity limits of the 26 revolute joints, by name."""
    joints = _urdf_joints(Path(path or urdf_path()))
    limits = {}
    for name in JOINT_NAMES:
        limit = joints[name].find('limit')
        limits[name] = JointLimit(float(limit.get('lower')), float(limit.get('upper')), float(limit.get('velocity')))
    return limits


def link_offset(child_link: str, parent_link: str = BASE_LINK, path: Path | None = None) -> np.ndarray:
    """Homogeneous transform parent_link -> child_link with every joint in between at zero.

    The head joints are held at zero by the walker, so base_link -> laser is a
    fixed offset (DESIGN.md: fixed offsets come from the URDF).
    """
    joints = _urdf_joints(Path(path or urdf_path())).values()
    joints_by_child = {joint.find('child').get('link'): joint for joint in joints}
    transform = np.eye(4)
    link = child_link
    while link != parent_link:
        if link not in joints_by_child:
            raise ValueError(f'link {child_link!r} is not below {parent_link!r} in the URDF')
        joint = joints_by_child[link]
        origin = joint.find('origin')
        step = np.eye(4)
        step[:3, :3] = _rotation_from_rpy(_vector(origin, 'rpy'))
        step[:3, 3] = _vector(origin, 'xyz')
        transform = step @ transform
        link = joint.find('parent').get('link')
    return transform


def base_to_laser() -> np.ndarray:
    """(x, y, z) of the laser frame in base_link, metres (its axes are base_link's)."""
    return link_offset(LASER_LINK)[:3, 3]
