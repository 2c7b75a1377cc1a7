"""The primitive NAO URDF: joints, mass, kinematics, and what robot_model reads from it."""
import xml.etree.ElementTree as ElementTree

import numpy as np
import pybullet
import pytest

from nao_foql_sim.robot_model import JOINT_NAMES, base_to_laser, joint_limits, link_offset, urdf_path

NAO_MASS_KG = 5.3


@pytest.fixture
def client():
    client = pybullet.connect(pybullet.DIRECT)
    yield client
    pybullet.disconnect(client)


def load(client, fixed=False):
    return pybullet.loadURDF(str(urdf_path()), useFixedBase=fixed, physicsClientId=client)


def link_index(client, body, name):
    for index in range(pybullet.getNumJoints(body, physicsClientId=client)):
        if pybullet.getJointInfo(body, index, physicsClientId=client)[12].decode() == name:
            return index
    raise KeyError(name)


def test_urdf_has_the_26_standard_nao_joints(client):
    body = load(client)
    revolute = [pybullet.getJointInfo(body, index, physicsClientId=client)[1].decode()
                for index in range(pybullet.getNumJoints(body, physicsClientId=client))
                if pybullet.getJointInfo(body, index, physicsClientId=client)[2] == pybullet.JOINT_REVOLUTE]
    assert sorted(revolute) == sorted(JOINT_NAMES)
    assert len(JOINT_NAMES) == 26
    assert pybullet.getBodyInfo(body, physicsClientId=client)[0].decode() == 'base_link'


def test_right_hip_yaw_pitch_mimics_the_left_one_so_the_robot_has_25_dof():
    joints = {joint.get('name'): joint for joint in ElementTree.parse(urdf_path()).getroot().iter('joint')}
    mimic = joints['RHipYawPitch'].find('mimic')
    assert mimic is not None and mimic.get('joint') == 'LHipYawPitch'
    assert sum(joints[name].find('mimic') is None for name in JOINT_NAMES) == 25


def test_total_mass_is_within_5_percent_of_nao(client):
    body = load(client)
    masses = [pybullet.getDynamicsInfo(body, link, physicsClientId=client)[0]
              for link in range(-1, pybullet.getNumJoints(body, physicsClientId=client))]
    assert sum(masses) == pytest.approx(NAO_MASS_KG, rel=0.05)


def test_joint_limits_match_published_nao_ranges():
    limits = joint_limits()
    assert limits['HeadYaw'].lower == pytest.approx(-2.0857, abs=1e-3)
    assert limits['HeadPitch'].upper == pytest.approx(0.5149, abs=1e-3)
    assert limits['LKneePitch'].upper == pytest.approx(2.1125, abs=1e-3)
    assert limits['LShoulderRoll'].lower == pytest.approx(-limits['RShoulderRoll'].upper)
    assert limits['LElbowRoll'].upper < 0.0 < limits['RElbowRoll'].lower
    assert all(limit.lower < limit.upper and limit.velocity > 0.0 for limit in limits.values())


def test_soles_touch_the_floor_when_base_link_is_on_it(client):
    body = load(client, fixed=True)
    for foot in ('LFoot', 'RFoot'):
        lowest = pybullet.getAABB(body, link_index(client, body, foot), physicsClientId=client)[0][2]
        assert lowest == pytest.approx(0.0, abs=2e-3)


def test_laser_offset_agrees_with_pybullet_forward_kinematics(client):
    body = load(client, fixed=True)
    laser_world = pybullet.getLinkState(body, link_index(client, body, 'laser'), computeForwardKinematics=True,
                                        physicsClientId=client)[4]
    np.testing.assert_allclose(base_to_laser(), laser_world, atol=1e-6)
    # Torso 0.333 m above the soles plus neck 0.1265 m plus the laser head's 0.12 m.
    assert base_to_laser()[2] == pytest.approx(0.33309 + 0.1265 + 0.120)


def test_link_offset_rejects_a_link_outside_the_chain():
    with pytest.raises(ValueError, match="'nowhere'"):
        link_offset('nowhere')
