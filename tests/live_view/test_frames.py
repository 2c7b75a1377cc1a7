"""Frames for viewers (nao_live_view.frames): the URDF's base_link -> laser, the tree, and /tf's CDR."""
import math

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from nao_foql_sim.robot_model import link_offset, urdf_path
from nao_live_view.frames import (BASE_LINK, LASER, MAP, ODOM, TF2_MSGS_DEFINITIONS, FrameTree, Transform,
                                  tf_message_cdr, urdf_offset)
from nao_live_view.ros2_schema import message_definition

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def test_laser_offset_from_the_urdf_is_the_simulators():
    translation, rotation = urdf_offset(urdf_path().read_text())
    expected = link_offset(LASER)
    assert np.allclose(translation, expected[:3, 3])
    assert np.allclose(rotation, (0.0, 0.0, 0.0, 1.0))


def test_urdf_offset_composes_rotations_along_the_chain():
    urdf = '''<robot name="r"><link name="base_link"/><link name="a"/><link name="laser"/>
      <joint name="j1" type="fixed"><parent link="base_link"/><child link="a"/>
        <origin xyz="1 0 0" rpy="0 0 1.5707963267948966"/></joint>
      <joint name="j2" type="revolute"><parent link="a"/><child link="laser"/><origin xyz="1 0 0.5"/></joint>
    </robot>'''
    translation, rotation = urdf_offset(urdf)
    assert np.allclose(translation, (1.0, 1.0, 0.5))
    assert np.allclose(rotation, (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)))


@pytest.mark.parametrize('text, reason', [('not xml', 'not XML'), ('<html/>', 'not a URDF'),
                                          ('<robot><link name="base_link"/></robot>', 'no chain')])
def test_a_bad_robot_description_is_refused_with_the_reason(text, reason):
    with pytest.raises(ValueError, match=reason):
        urdf_offset(text)


def test_the_tree_refuses_other_frames_and_non_finite_poses():
    tree = FrameTree()
    assert tree.set_odometry('map', BASE_LINK, 1, (0, 0, 0), (0, 0, 0, 1)) is None
    assert tree.set_odometry(ODOM, 'torso', 1, (0, 0, 0), (0, 0, 0, 1)) is None
    assert tree.set_odometry(ODOM, BASE_LINK, 1, (math.nan, 0, 0), (0, 0, 0, 1)) is None
    assert tree.set_odometry(ODOM, BASE_LINK, 1, (0, 0, 0), (0, 0, 0, 0)) is None
    assert tree.set_map_to_odom(ODOM, 1, (0, 0, 0), (0, 0, 0, 1)) is None
    assert tree.dynamic() == []
    odom = tree.set_odometry(ODOM, BASE_LINK, 5, (1, 2, 0), (0, 0, 0, 1.25))   # normalised
    assert odom.rotation == (0.0, 0.0, 0.0, 1.0)
    tree.set_map_to_odom(MAP, 3, (0.1, 0, 0), (0, 0, 0, 1))
    frames = tree.dynamic(stamp_ns=5)
    assert [(f.parent, f.child, f.stamp_ns) for f in frames] == [(MAP, ODOM, 5), (ODOM, BASE_LINK, 5)]


def test_tf_message_cdr_reads_back_as_tf2_msgs_tfmessage():
    transforms = [Transform(MAP, ODOM, 1_500_000_001, (1.0, 2.0, 3.0), (0.0, 0.0, 0.6, 0.8)),
                  Transform(ODOM, BASE_LINK, 7, (0.1, 0.2, 0.3), (0.0, 0.0, 0.0, 1.0)),
                  Transform(BASE_LINK, LASER, 0, (0.0, 0.0, 0.57959), (0.0, 0.0, 0.0, 1.0))]
    message = TYPESTORE.deserialize_cdr(tf_message_cdr(transforms), 'tf2_msgs/msg/TFMessage')
    assert len(message.transforms) == 3
    for read, written in zip(message.transforms, transforms):
        assert (read.header.frame_id, read.child_frame_id) == (written.parent, written.child)
        assert read.header.stamp.sec * 1_000_000_000 + read.header.stamp.nanosec == written.stamp_ns
        t, q = read.transform.translation, read.transform.rotation
        assert (t.x, t.y, t.z) == written.translation and (q.x, q.y, q.z, q.w) == written.rotation
    assert TYPESTORE.deserialize_cdr(tf_message_cdr([]), 'tf2_msgs/msg/TFMessage').transforms == []


def test_tfmessage_schema_names_every_nested_type():
    text = message_definition('tf2_msgs/msg/TFMessage', extra=TF2_MSGS_DEFINITIONS)
    assert text.startswith('geometry_msgs/TransformStamped[] transforms')
    for nested in ('geometry_msgs/TransformStamped', 'std_msgs/Header', 'builtin_interfaces/Time',
                   'geometry_msgs/Transform', 'geometry_msgs/Vector3', 'geometry_msgs/Quaternion'):
        assert f'\nMSG: {nested}\n' in text
