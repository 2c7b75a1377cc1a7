"""Record every topic of a ROS graph to an MCAP file in the rosbag2 layout.

rosbag2 and the real `ros2 bag` are not on PyPI, so this writes what rosbag2's
MCAP storage plug-in writes, with the `mcap` library: profile "ros2", one
schema per type (encoding "ros2msg": the .msg text followed by every nested
definition), channels with message encoding "cdr" and the publisher's offered
QoS, and the raw CDR bytes of each message as received. `ros2 bag info/play`,
Foxglove and `rosbags` read it.

It also writes the frames, which no node publishes (tf2 is not on PyPI):
/tf (map -> odom from /slam/map_to_odom, odom -> base_link from /odom, one
message per /odom) and /tf_static (base_link -> laser from
/robot_description), with the schema tf2_msgs/msg/TFMessage, so that
Foxglove's 3D panel and `ros2 bag play` users get them too
(nao_live_view.frames has the derivation and the CDR).
"""
import time
from pathlib import Path

import yaml
from geometry_msgs.msg import PoseStamped
from mcap.writer import CompressionType, Writer
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from nao_live_view.frames import TF2_MSGS_DEFINITIONS, TF_MESSAGE, FrameTree, stamp_to_ns, tf_message_cdr
from nao_live_view.qos import subscription_qos  # noqa: F401  (topic_echo and network_bench use it from here)
from nao_live_view.ros2_schema import message_definition
from rosgraph_types import message_class

TF_TOPIC, TF_STATIC_TOPIC = '/tf', '/tf_static'
RELIABLE, TRANSIENT_LOCAL, VOLATILE, AUTOMATIC = 1, 1, 2, 1   # rclpy's QoS policy values, as rosbag2 writes them


def _offered_qos_yaml(policies):
    """rosbag2's offered_qos_profiles: [(reliability, durability, liveliness)] of the publishers."""
    profiles = [{
        'history': 3, 'depth': 0, 'reliability': int(reliability), 'durability': int(durability),
        'deadline': {'sec': 2147483647, 'nsec': 4294967295}, 'lifespan': {'sec': 2147483647, 'nsec': 4294967295},
        'liveliness': int(liveliness),
        'liveliness_lease_duration': {'sec': 2147483647, 'nsec': 4294967295},
        'avoid_ros_namespace_conventions': False} for reliability, durability, liveliness in policies]
    return yaml.safe_dump(profiles, default_flow_style=False)


def _policies(infos):
    return [(info.qos_profile.reliability, info.qos_profile.durability, info.qos_profile.liveliness)
            for info in infos]


class McapRecorder:
    """Subscribes (raw) to every topic that appears in the graph and writes it to an MCAP file."""

    def __init__(self, node, path, rediscover_period_s=0.5):
        self.node = node
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.path, 'wb')
        self._writer = Writer(self._stream, compression=CompressionType.ZSTD)
        self._writer.start(profile='ros2', library='nao-foql mcap_recorder')
        self._schemas = {}
        self._channels = {}
        self._subscriptions = []
        self.message_counts = {}
        self.frames = FrameTree()
        self._frame_sources = {'/odom': (Odometry, self._on_odom), '/slam/map_to_odom': (PoseStamped,
                                                                                         self._on_map_to_odom),
                               '/robot_description': (String, self._on_robot_description)}
        self._timer = node.create_timer(rediscover_period_s, self.discover)

    def discover(self):
        """Subscribe to topics that have publishers and are not recorded yet."""
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self._channels or len(types) != 1 or topic in (TF_TOPIC, TF_STATIC_TOPIC):
                continue  # /tf and /tf_static are this recorder's own (the frames derived below)
            infos = self.node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            self._register(topic, types[0], _policies(infos))
            self._subscriptions.append(self.node.create_subscription(
                message_class(types[0]), topic, self._writer_for(topic), subscription_qos(infos), raw=True))

    def _register(self, topic, type_name, policies):
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding='ros2msg',
                data=message_definition(type_name, extra=TF2_MSGS_DEFINITIONS).encode())
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schemas[type_name],
            metadata={'offered_qos_profiles': _offered_qos_yaml(policies)})
        self.message_counts[topic] = 0

    def _add(self, topic, data, now):
        self._writer.add_message(channel_id=self._channels[topic], log_time=now, data=data, publish_time=now,
                                 sequence=self.message_counts[topic])
        self.message_counts[topic] += 1

    def _writer_for(self, topic):
        source = self._frame_sources.get(topic)

        def write(data):
            now = self.node.get_clock().now().nanoseconds or time.time_ns()
            self._add(topic, data, now)
            if source is not None:
                source[1](deserialize_message(data, source[0]), now)
        return write

    def _write_frames(self, topic, transforms, now, latched=False):
        if not transforms:
            return
        if topic not in self._channels:
            self._register(topic, TF_MESSAGE, [(RELIABLE, TRANSIENT_LOCAL if latched else VOLATILE, AUTOMATIC)])
        self._add(topic, tf_message_cdr(transforms), now)

    def _on_odom(self, msg, now):
        pose = msg.pose.pose
        stamp = stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
        if self.frames.set_odometry(msg.header.frame_id, msg.child_frame_id, stamp,
                                    (pose.position.x, pose.position.y, pose.position.z),
                                    (pose.orientation.x, pose.orientation.y, pose.orientation.z,
                                     pose.orientation.w)) is not None:
            self._write_frames(TF_TOPIC, self.frames.dynamic(stamp), now)

    def _on_map_to_odom(self, msg, _now):
        pose = msg.pose
        self.frames.set_map_to_odom(msg.header.frame_id, stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec),
                                    (pose.position.x, pose.position.y, pose.position.z),
                                    (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w))

    def _on_robot_description(self, msg, now):
        try:
            laser = self.frames.set_robot_description(msg.data)
        except ValueError:
            return  # no laser frame in the recording; the description itself is recorded as it came
        self._write_frames(TF_STATIC_TOPIC, [laser], now, latched=True)

    def close(self):
        self.node.destroy_timer(self._timer)
        for subscription in self._subscriptions:
            self.node.destroy_subscription(subscription)
        self._writer.finish()
        self._stream.close()
