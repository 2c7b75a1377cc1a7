"""The frames a viewer needs, map -> odom -> base_link -> laser, as plain transforms (no rclpy, no tf2).

tf2 is not on PyPI, so no node publishes /tf; the graph carries the pieces:
- map -> odom: FastSLAM's correction, /slam/map_to_odom (PoseStamped in map: the odom frame's pose);
- odom -> base_link: the odometry, /odom (Odometry: the pose of base_link in odom);
- base_link -> laser: fixed, from the robot description (/robot_description, the URDF), with every joint
  on the way at zero, as the walker holds the head.
FrameTree keeps the latest of each and gives the transforms to send; the live view turns them into
Foxglove FrameTransforms and the MCAP recorder into /tf and /tf_static (tf2_msgs/msg/TFMessage, written
here as CDR with the definition below, since no wheel carries tf2_msgs).
"""
import math
import struct
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass

import numpy as np

MAP, ODOM, BASE_LINK, LASER = 'map', 'odom', 'base_link', 'laser'
TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
TF2_MSGS_DEFINITIONS = {'tf2_msgs/TFMessage': 'geometry_msgs/TransformStamped[] transforms\n'}
"""tf2_msgs/msg/TFMessage.msg as ROS 2 Jazzy ships it (ros2/geometry2), for message_definition(extra=...)."""


@dataclass(frozen=True)
class Transform:
    """The pose of `child` in `parent` at stamp_ns: translation (x, y, z), rotation quaternion (x, y, z, w)."""
    parent: str
    child: str
    stamp_ns: int
    translation: tuple
    rotation: tuple


def stamp_to_ns(sec, nanosec):
    return int(sec) * 1_000_000_000 + int(nanosec)


def _finite(values):
    return all(math.isfinite(v) for v in values)


def pose_transform(parent, child, stamp_ns, position, orientation):
    """A Transform from a pose (x, y, z) + quaternion (x, y, z, w); None if not finite or not a rotation."""
    position, orientation = tuple(map(float, position)), tuple(map(float, orientation))
    if not (_finite(position) and _finite(orientation)):
        return None
    norm = math.sqrt(sum(v * v for v in orientation))
    if not 0.5 < norm < 1.5:
        return None
    return Transform(parent, child, int(stamp_ns), position, tuple(v / norm for v in orientation))


def _rotation_from_rpy(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), \
        math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _quaternion_from_matrix(m):
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    else:
        i = int(np.argmax([m[0, 0], m[1, 1], m[2, 2]]))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i], q[j], q[k] = 0.25 * s, (m[j, i] + m[i, j]) / s, (m[k, i] + m[i, k]) / s
        q = tuple(q)
    norm = math.sqrt(sum(v * v for v in q))
    return tuple(float(v) / norm for v in q)


def urdf_offset(urdf_text, parent=BASE_LINK, child=LASER):
    """(translation, quaternion) of child in parent from a URDF, every joint between them at zero.

    ValueError if the text is not a URDF or has no chain of joints from parent down to child.
    """
    try:
        root = ElementTree.fromstring(urdf_text)
    except ElementTree.ParseError as error:
        raise ValueError(f'robot description is not XML: {error}') from None
    if root.tag != 'robot':
        raise ValueError(f'robot description is not a URDF (root element <{root.tag}>, not <robot>)')
    joint_to = {}
    for joint in root.iter('joint'):
        parent_el, child_el = joint.find('parent'), joint.find('child')
        if parent_el is not None and child_el is not None:
            joint_to[child_el.get('link')] = (parent_el.get('link'), joint.find('origin'))
    chain, link = [], child
    while link != parent:
        if link not in joint_to or len(chain) > len(joint_to):
            raise ValueError(f'the robot description has no chain of joints from {parent} to {child}')
        up, origin = joint_to[link]
        chain.append(origin)
        link = up
    matrix = np.eye(4)
    for origin in reversed(chain):
        xyz = [float(v) for v in (origin.get('xyz', '0 0 0') if origin is not None else '0 0 0').split()]
        rpy = [float(v) for v in (origin.get('rpy', '0 0 0') if origin is not None else '0 0 0').split()]
        step = np.eye(4)
        step[:3, :3], step[:3, 3] = _rotation_from_rpy(*rpy), xyz
        matrix = matrix @ step
    return tuple(float(v) for v in matrix[:3, 3]), _quaternion_from_matrix(matrix[:3, :3])


class FrameTree:
    """The latest map -> odom, odom -> base_link and base_link -> laser; feed it messages' values."""

    def __init__(self):
        self.map_to_odom = None
        self.odom_to_base = None
        self.base_to_laser = None   # from the robot description; static

    def set_robot_description(self, urdf_text):
        """base_link -> laser from the URDF; returns it (ValueError if the URDF does not have it)."""
        translation, rotation = urdf_offset(urdf_text)
        self.base_to_laser = Transform(BASE_LINK, LASER, 0, translation, rotation)
        return self.base_to_laser

    def set_map_to_odom(self, frame_id, stamp_ns, position, orientation):
        """The correction (the odom frame's pose in map); returns the Transform, or None if refused."""
        if frame_id != MAP:
            return None
        self.map_to_odom = pose_transform(MAP, ODOM, stamp_ns, position, orientation)
        return self.map_to_odom

    def set_odometry(self, frame_id, child_frame_id, stamp_ns, position, orientation):
        """base_link's pose in odom; returns the Transform, or None if refused (other frames, not finite)."""
        if frame_id != ODOM or child_frame_id != BASE_LINK:
            return None
        self.odom_to_base = pose_transform(ODOM, BASE_LINK, stamp_ns, position, orientation)
        return self.odom_to_base

    def dynamic(self, stamp_ns=None):
        """The moving transforms known so far; map -> odom restamped to stamp_ns (it holds until corrected)."""
        transforms = []
        if self.map_to_odom is not None:
            latest = self.map_to_odom
            if stamp_ns is not None:
                latest = Transform(latest.parent, latest.child, int(stamp_ns), latest.translation, latest.rotation)
            transforms.append(latest)
        if self.odom_to_base is not None:
            transforms.append(self.odom_to_base)
        return transforms


class _CdrWriter:
    """Little-endian plain CDR (XCDR1), alignment relative to the end of the 4-byte encapsulation header."""

    def __init__(self):
        self.body = bytearray()

    def _align(self, size):
        self.body.extend(b'\x00' * (-len(self.body) % size))

    def uint32(self, value):
        self._align(4)
        self.body.extend(struct.pack('<I', value))

    def int32(self, value):
        self._align(4)
        self.body.extend(struct.pack('<i', value))

    def string(self, text):
        data = text.encode() + b'\x00'
        self.uint32(len(data))
        self.body.extend(data)

    def float64s(self, values):
        self._align(8)
        self.body.extend(struct.pack(f'<{len(values)}d', *values))

    def bytes(self):
        return b'\x00\x01\x00\x00' + bytes(self.body)


def tf_message_cdr(transforms, stamp_ns=None):
    """CDR bytes of a tf2_msgs/msg/TFMessage holding the transforms (each with its own stamp unless stamp_ns)."""
    writer = _CdrWriter()
    writer.uint32(len(transforms))
    for transform in transforms:
        ns = transform.stamp_ns if stamp_ns is None else int(stamp_ns)
        writer.int32(ns // 1_000_000_000)
        writer.uint32(ns % 1_000_000_000)
        writer.string(transform.parent)
        writer.string(transform.child)
        writer.float64s(transform.translation)
        writer.float64s(transform.rotation)
    return writer.bytes()
