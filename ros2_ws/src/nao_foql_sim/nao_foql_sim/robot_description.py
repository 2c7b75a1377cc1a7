"""/robot_description: the URDF as a latched std_msgs/String, as robot_state_publisher publishes it.

The robot nodes (nao_sim and nao_bridge) own it: they drive the robot the URDF
describes, the URDF ships in this package, and so a recording (`--record`) and
any viewer (Foxglove's URDF layer, RViz's RobotModel) get the model whether or
not the live view runs. Reliable, transient local, depth 1: a viewer that
joins later still receives it. The joints move with /joint_states.
"""
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from nao_foql_sim.robot_model import urdf_path

TOPIC = '/robot_description'
QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def publish_robot_description(node):
    """Publish the URDF once on /robot_description (latched); returns the publisher, to keep alive."""
    publisher = node.create_publisher(String, TOPIC, QOS)
    publisher.publish(String(data=urdf_path().read_text()))
    return publisher
