"""--record writes the frames no node publishes: /tf and /tf_static as tf2_msgs/msg/TFMessage (rosbag2 layout)."""
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from mcap_recorder import McapRecorder
from nao_foql_sim.robot_model import urdf_path

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def odometry(x, stamp_s):
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'
    msg.header.stamp.sec = stamp_s
    msg.pose.pose.position.x = x
    msg.pose.pose.orientation.w = 1.0
    return msg


@pytest.mark.slow
def test_the_recording_has_tf_and_tf_static_from_odometry_correction_and_description(ros_graph, tmp_path):
    node = ros_graph.node
    description = node.create_publisher(String, '/robot_description', LATCHED)
    description.publish(String(data=urdf_path().read_text()))
    correction = node.create_publisher(PoseStamped, '/slam/map_to_odom', 10)
    odom = node.create_publisher(Odometry, '/odom', 10)
    path = tmp_path / 'frames.mcap'
    recorder = McapRecorder(node, path, rediscover_period_s=0.1)
    ros_graph.spin_until(lambda: {'/odom', '/slam/map_to_odom', '/robot_description'} <= set(recorder.message_counts)
                         and recorder.message_counts['/robot_description'] == 1, 20.0, 'the recorder subscribing')
    ros_graph.spin_until(lambda: correction.get_subscription_count() and odom.get_subscription_count(), 20.0,
                         'the recorder matching')
    fix = PoseStamped()
    fix.header.frame_id = 'map'
    fix.pose.position.y = 0.25
    fix.pose.orientation.w = 1.0
    correction.publish(fix)
    ros_graph.spin_until(lambda: recorder.message_counts['/slam/map_to_odom'] == 1, 20.0, 'the correction')
    for i in range(3):
        odom.publish(odometry(0.1 * i, i + 1))
    ros_graph.spin_until(lambda: recorder.message_counts.get('/tf', 0) == 3, 20.0, 'three /tf messages')
    recorder.close()

    from rosbags.highlevel import AnyReader
    with AnyReader([path]) as reader:
        connections = {c.topic: c for c in reader.connections}
        assert connections['/tf'].msgtype == connections['/tf_static'].msgtype == 'tf2_msgs/msg/TFMessage'
        (static_qos,) = connections['/tf_static'].ext.offered_qos_profiles
        assert static_qos.durability.name == 'TRANSIENT_LOCAL'   # as tf2's static broadcaster offers it
        tf = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=[connections['/tf']])]
        static = [reader.deserialize(raw, c.msgtype)
                  for c, _, raw in reader.messages(connections=[connections['/tf_static']])]
    assert [[(t.header.frame_id, t.child_frame_id) for t in m.transforms] for m in tf] == \
        [[('map', 'odom'), ('odom', 'base_link')]] * 3
    assert [m.transforms[1].transform.translation.x for m in tf] == pytest.approx([0.0, 0.1, 0.2])
    assert all(m.transforms[0].transform.translation.y == 0.25 for m in tf)
    assert [m.transforms[0].header.stamp.sec for m in tf] == [1, 2, 3]     # the correction at the odometry's stamp
    (laser,) = static[0].transforms
    assert (laser.header.frame_id, laser.child_frame_id) == ('base_link', 'laser')
    assert laser.transform.translation.z == pytest.approx(0.57959)
