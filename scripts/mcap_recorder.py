"""Record every topic of a ROS graph to an MCAP file in the rosbag2 layout.

rosbag2 and the real `ros2 bag` are not on PyPI, so this writes what rosbag2's
MCAP storage plug-in writes, with the `mcap` library: profile "ros2", one
schema per type (encoding "ros2msg": the .msg text followed by every nested
definition), channels with message encoding "cdr" and the publisher's offered
QoS, and the raw CDR bytes of each message as received. `ros2 bag info/play`,
Foxglove and `rosbags` read it.
"""
import os
import re
import sys
import time
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from rosgraph_types import message_class

_SEPARATOR = '=' * 80
_PRIMITIVES = {
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32',
    'int64', 'uint64', 'string', 'wstring', 'time', 'duration'}


def _field_types(definition, package):
    """Complex field types ('pkg/Name') used by a .msg definition."""
    types = []
    for line in definition.splitlines():
        tokens = line.split('#', 1)[0].split()
        if len(tokens) < 2 or '=' in line.split('#', 1)[0]:
            continue  # blank, comment or constant
        base = re.sub(r'<=\d+', '', re.sub(r'\[[^\]]*\]$', '', tokens[0]))
        if base not in _PRIMITIVES:
            types.append(base if '/' in base else f'{package}/{base}')
    return types


def _definition(type_name):
    """The .msg text of 'pkg/Name', from the ament prefixes (a sourced ROS) or this venv."""
    package, name = type_name.split('/')
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p] + [sys.prefix]
    for prefix in prefixes:
        path = Path(prefix) / 'share' / package / 'msg' / f'{name}.msg'
        if path.is_file():
            return path.read_text()
    raise FileNotFoundError(f'no definition of {type_name} under share/{package}/msg in {prefixes}')


def message_definition(type_name):
    """The ros2msg schema text for 'pkg/msg/Name': its .msg plus all nested definitions."""
    package, _, name = type_name.split('/')
    root = f'{package}/{name}'
    text = _definition(root)
    seen, pending, parts = {root}, _field_types(text, package), [text]
    while pending:
        nested = pending.pop(0)
        if nested in seen:
            continue
        seen.add(nested)
        nested_text = _definition(nested)
        parts.append(f'{_SEPARATOR}\nMSG: {nested}\n{nested_text}')
        pending.extend(_field_types(nested_text, nested.split('/')[0]))
    return '\n'.join(parts)


def _offered_qos_yaml(infos):
    profiles = [{
        'history': 3, 'depth': 0,
        'reliability': int(info.qos_profile.reliability), 'durability': int(info.qos_profile.durability),
        'deadline': {'sec': 2147483647, 'nsec': 4294967295}, 'lifespan': {'sec': 2147483647, 'nsec': 4294967295},
        'liveliness': int(info.qos_profile.liveliness),
        'liveliness_lease_duration': {'sec': 2147483647, 'nsec': 4294967295},
        'avoid_ros_namespace_conventions': False} for info in infos]
    return yaml.safe_dump(profiles, default_flow_style=False)


def subscription_qos(infos):
    """QoS that matches every publisher and still gets latched messages (as rosbag2 adapts)."""
    reliable = all(info.qos_profile.reliability == ReliabilityPolicy.RELIABLE for info in infos)
    latched = all(info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for info in infos)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=100,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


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
        self._timer = node.create_timer(rediscover_period_s, self.discover)

    def discover(self):
        """Subscribe to topics that have publishers and are not recorded yet."""
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self._channels or len(types) != 1:
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            type_name = types[0]
            if type_name not in self._schemas:
                self._schemas[type_name] = self._writer.register_schema(
                    name=type_name, encoding='ros2msg', data=message_definition(type_name).encode())
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding='cdr', schema_id=self._schemas[type_name],
                metadata={'offered_qos_profiles': _offered_qos_yaml(infos)})
            self.message_counts[topic] = 0
            self._subscriptions.append(self.node.create_subscription(
                message_class(type_name), topic, self._writer_for(topic), subscription_qos(infos), raw=True))

    def _writer_for(self, topic):
        channel_id = self._channels[topic]

        def write(data):
            now = self.node.get_clock().now().nanoseconds or time.time_ns()
            self._writer.add_message(channel_id=channel_id, log_time=now, data=data, publish_time=now,
                                     sequence=self.message_counts[topic])
            self.message_counts[topic] += 1
        return write

    def close(self):
        self.node.destroy_timer(self._timer)
        for subscription in self._subscriptions:
            self.node.destroy_subscription(subscription)
        self._writer.finish()
        self._stream.close()
