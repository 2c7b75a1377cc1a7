"""The QoS with which to read a topic: it matches every publisher and still gets latched messages."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def subscription_qos(infos, depth=100):
    """As rosbag2 adapts: reliable only if every publisher is, transient local only if every publisher is.

    infos: the publishers' TopicEndpointInfo (node.get_publishers_info_by_topic).
    """
    reliable = all(info.qos_profile.reliability == ReliabilityPolicy.RELIABLE for info in infos)
    latched = all(info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for info in infos)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
