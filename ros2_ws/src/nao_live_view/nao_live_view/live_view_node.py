"""ROS node `live_view`: every topic of the graph relayed over the Foxglove WebSocket protocol, with the frames.

It only subscribes. Each topic with publishers and one type is advertised as
a channel with its ROS 2 schema (`ros2msg` text, `cdr` messages), as
Foxglove's ROS 2 bridge does; the graph is looked up again every
`rediscover_period_s` for topics that appear later, change type, get a second
type or vanish (ros2_schema.py, relay.py). A topic is read from the graph
only while some client subscribes to its channel, with a QoS that matches its
publishers (latched topics replay their last message), and its raw CDR bytes
are passed on unchanged, stamped with this node's clock (sim time under
use_sim_time).

The channel `tf_topic` (/tf) carries foxglove.FrameTransforms: map -> odom
from /slam/map_to_odom, odom -> base_link from /odom, base_link -> laser from
/robot_description (frames.py), which is what Foxglove's 3D panel uses.

The server (foxglove-sdk) keeps a bounded backlog per client
(`message_backlog_size`, the oldest message dropped when it is full), so a
slow or vanished client costs memory up to that bound and never blocks a
callback. It spins on rclpy's EventsExecutor (experimental in Jazzy; half the
CPU per relayed message of the SingleThreadedExecutor, which `executor`
selects instead). It binds to 127.0.0.1 unless `host` says otherwise; the protocol
has no authentication, so another address is warned about.
"""
import importlib
import signal
import sys
import threading
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

import foxglove
from foxglove.channels import FrameTransformsChannel
from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3
from foxglove.websocket import ServerListener

from nao_live_view.exposure import is_loopback, no_authentication_warning
from nao_live_view.frames import FrameTree, stamp_to_ns
from nao_live_view.parameters import Spec, declare
from nao_live_view.qos import subscription_qos
from nao_live_view.relay import ADVERTISE, CONFLICT, RESERVED, RETYPE, VANISH, TopicTable
from nao_live_view.ros2_schema import cached_message_definition

SPECS = [
    Spec('host', '127.0.0.1', 'address the WebSocket server binds to; anything but loopback exposes every topic '
         'to whoever reaches it (the protocol has no authentication)'),
    Spec('port', 8765, 'TCP port of the WebSocket server (0: any free port, logged)', low=0, high=65535),
    Spec('rediscover_period_s', 1.0, 'look the graph up for new, retyped and vanished topics this often [s]',
         low=0.05, high=60.0),
    Spec('message_backlog_size', 1024, 'messages queued per client; the oldest is dropped when it is full',
         low=1, high=1_000_000),
    Spec('tf_topic', '/tf', 'channel of the foxglove.FrameTransforms (map -> odom -> base_link -> laser)'),
    Spec('executor', 'events', 'events: rclpy.experimental.EventsExecutor (half the CPU per relayed message, '
         'README "Watch it live"); single_threaded: rclpy\'s SingleThreadedExecutor'),
]
EXECUTORS = ('events', 'single_threaded')
def message_class(type_name):
    """The Python class of 'pkg/msg/Name' (imported by name, as `ros2 topic echo` finds it)."""
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


SYNC_PERIOD_S = 0.05        # how soon a client's subscription reaches the graph [s, node clock]
SPIN_PERIOD_S = 0.1
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def build(values):
    """Check the parameter values (ValueError naming the bad one)."""
    if not values['host'].strip():
        raise ValueError('host must not be empty')
    if values['executor'] not in EXECUTORS:
        raise ValueError(f'executor must be one of {", ".join(EXECUTORS)}, got {values["executor"]!r}')
    if not values['tf_topic'].startswith('/'):
        raise ValueError(f'tf_topic must be an absolute topic name, got {values["tf_topic"]!r}')
    return values


def _frame_transform(transform, stamp_ns):
    ns = transform.stamp_ns or stamp_ns
    return FrameTransform(
        timestamp=Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000),
        parent_frame_id=transform.parent, child_frame_id=transform.child,
        translation=Vector3(x=transform.translation[0], y=transform.translation[1], z=transform.translation[2]),
        rotation=Quaternion(x=transform.rotation[0], y=transform.rotation[1], z=transform.rotation[2],
                            w=transform.rotation[3]))


class Relay:
    """One relayed topic: its channel, and its ROS subscription while a client subscribes."""

    def __init__(self, topic, type_name, channel):
        self.topic, self.type_name, self.channel = topic, type_name, channel
        self.subscription = None
        self.latched = False      # every publisher transient local: a new client needs the last message replayed
        self.messages = 0


class SubscribeListener(ServerListener):
    """The server's callbacks (its own threads): remember which channels a client newly subscribed to.

    The SDK calls every ServerListener callback it knows (on_unsubscribe when a client leaves or a channel
    closes); the base class answers those this node does not need."""

    def __init__(self):
        self._lock = threading.Lock()
        self._subscribed = set()

    def on_subscribe(self, client, channel):
        with self._lock:
            self._subscribed.add(channel.id)

    def take(self):
        with self._lock:
            taken, self._subscribed = self._subscribed, set()
        return taken


class LiveViewNode(Node):
    def __init__(self):
        super().__init__('live_view')
        values = build(declare(self, SPECS))
        self.host, self.tf_topic, self.executor_kind = values['host'], values['tf_topic'], values['executor']
        self.table = TopicTable(reserved=[self.tf_topic])
        self.relays = {}
        self.tree = FrameTree()
        self._frame_subscriptions = []
        self._unknown_types = set()
        self.listener = SubscribeListener()
        self.server = foxglove.start_server(name='nao-foql live_view', host=self.host, port=values['port'],
                                            message_backlog_size=values['message_backlog_size'],
                                            server_listener=self.listener)
        self.port = self.server.port
        self.get_logger().info(f'Foxglove WebSocket server on ws://{self.host}:{self.port} (subprotocol '
                               f'foxglove.sdk.v1); open it in Foxglove with "Open connection" > Foxglove WebSocket')
        if not is_loopback(self.host):
            self.get_logger().warn(no_authentication_warning(self.host, self.port))
        self.tf_channel = FrameTransformsChannel(self.tf_topic)
        self.discover()
        self.create_timer(values['rediscover_period_s'], self.discover)
        self.create_timer(SYNC_PERIOD_S, self.sync_subscriptions)

    def now_ns(self):
        return self.get_clock().now().nanoseconds or time.time_ns()

    def graph(self):
        """{topic: (types, publisher count)} as the graph shows it now."""
        return {topic: (types, self.count_publishers(topic)) for topic, types in self.get_topic_names_and_types()}

    def discover(self):
        """Advertise new topics, re-advertise retyped ones, close vanished ones (one log line each)."""
        log = self.get_logger()
        for event in self.table.update(self.graph()):
            if event.kind in (VANISH, RETYPE) and event.topic in self.relays:
                self._close(event.topic)
            if event.kind == VANISH:
                log.info(f'{event.topic} ({event.type_name}) has no publisher any more: its channel is closed')
            elif event.kind == CONFLICT:
                log.warn(f'{event.topic} has {len(event.types)} types ({", ".join(event.types)}): not relayed '
                         f'until it has one')
            elif event.kind == RESERVED:
                log.warn(f'{event.topic} ({", ".join(event.types)}) is published in the graph, but the live view '
                         f'serves its own frames on that channel: not relayed (set tf_topic to another name to '
                         f'see it)')
            elif event.kind in (ADVERTISE, RETYPE):
                self._advertise(event.topic, event.type_name, retyped=event.kind == RETYPE)

    def _advertise(self, topic, type_name, retyped=False):
        try:
            definition = cached_message_definition(type_name)
        except (FileNotFoundError, ValueError) as error:
            if type_name not in self._unknown_types:
                self._unknown_types.add(type_name)
                self.get_logger().warn(f'{topic}: no ros2msg definition of {type_name} here ({error}): not relayed')
            self.table.relayed.pop(topic, None)
            return
        schema = foxglove.Schema(name=type_name, encoding='ros2msg', data=definition.encode())
        channel = foxglove.Channel(topic, schema=schema, message_encoding='cdr')
        self.relays[topic] = Relay(topic, type_name, channel)
        self.get_logger().info(f'{"re-advertised" if retyped else "relaying"} {topic} ({type_name})')

    def _close(self, topic):
        relay = self.relays.pop(topic)
        if relay.subscription is not None:
            self.destroy_subscription(relay.subscription)
        relay.channel.close()

    def sync_subscriptions(self):
        """Read a topic from the graph exactly while some client subscribes to its channel. A latched topic is
        subscribed afresh when another client joins, so that its publishers replay the last message (the clients
        already there get it twice)."""
        joined = self.listener.take()
        for relay in self.relays.values():
            again = relay.subscription is not None and relay.latched and relay.channel.id() in joined
            if again:
                self.destroy_subscription(relay.subscription)
                relay.subscription = None
            wanted = relay.channel.has_sinks()
            if wanted and relay.subscription is None:
                infos = self.get_publishers_info_by_topic(relay.topic)
                if not infos:
                    continue
                relay.subscription = self._raw_subscription(relay, infos, again)
                if relay.subscription is None:
                    continue
            elif not wanted and relay.subscription is not None:
                self.destroy_subscription(relay.subscription)
                relay.subscription = None
                self.get_logger().info(f'no client subscribes to {relay.topic} any more: no longer read '
                                       f'({relay.messages} messages relayed)')
        wanted = self.tf_channel.has_sinks()
        if wanted and not self._frame_subscriptions:
            self._frame_subscriptions = [
                self.create_subscription(String, '/robot_description', self.on_robot_description, LATCHED),
                self.create_subscription(PoseStamped, '/slam/map_to_odom', self.on_map_to_odom, 10),
                self.create_subscription(Odometry, '/odom', self.on_odom, 10)]
        elif not wanted and self._frame_subscriptions:
            for subscription in self._frame_subscriptions:
                self.destroy_subscription(subscription)
            self._frame_subscriptions = []

    def _raw_subscription(self, relay, infos, again=False):
        """A raw subscription (the CDR bytes as received, never deserialized) that logs to the channel."""
        try:
            kind = message_class(relay.type_name)
        except (ImportError, AttributeError, ValueError) as error:
            if relay.type_name not in self._unknown_types:
                self._unknown_types.add(relay.type_name)
                self.get_logger().warn(f'{relay.topic}: cannot import {relay.type_name} ({error}): not relayed')
            return None
        channel, clock = relay.channel, self.get_clock()
        qos = subscription_qos(infos)
        relay.latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL

        def forward(data):
            channel.log(data, log_time=clock.now().nanoseconds or time.time_ns())
            relay.messages += 1
        if not again:
            self.get_logger().info(f'a client subscribed to {relay.topic}: reading it from the graph')
        return self.create_subscription(kind, relay.topic, forward, qos, raw=True)

    def on_robot_description(self, msg):
        try:
            self.tree.set_robot_description(msg.data)
        except ValueError as error:
            self.get_logger().warn(f'/robot_description: {error}; no base_link -> laser frame',
                                   throttle_duration_sec=10.0)
            return
        self.log_frames([self.tree.base_to_laser])

    def on_map_to_odom(self, msg):
        pose = msg.pose
        transform = self.tree.set_map_to_odom(msg.header.frame_id, stamp_to_ns(msg.header.stamp.sec,
                                                                                msg.header.stamp.nanosec),
                                              (pose.position.x, pose.position.y, pose.position.z),
                                              (pose.orientation.x, pose.orientation.y, pose.orientation.z,
                                               pose.orientation.w))
        if transform is None:
            self.get_logger().warn(f'/slam/map_to_odom in frame {msg.header.frame_id!r} or not finite: ignored',
                                   throttle_duration_sec=10.0)

    def on_odom(self, msg):
        pose = msg.pose.pose
        stamp = stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)
        transform = self.tree.set_odometry(msg.header.frame_id, msg.child_frame_id, stamp,
                                           (pose.position.x, pose.position.y, pose.position.z),
                                           (pose.orientation.x, pose.orientation.y, pose.orientation.z,
                                            pose.orientation.w))
        if transform is None:
            self.get_logger().warn(f'/odom {msg.header.frame_id!r} -> {msg.child_frame_id!r} (not odom -> '
                                   f'base_link) or not finite: ignored', throttle_duration_sec=10.0)
            return
        frames = self.tree.dynamic(stamp)
        if self.tree.base_to_laser is not None:
            frames.append(self.tree.base_to_laser)
        self.log_frames(frames, stamp)

    def log_frames(self, transforms, stamp_ns=None):
        stamp_ns = stamp_ns or self.now_ns()
        self.tf_channel.log(FrameTransforms(transforms=[_frame_transform(t, stamp_ns) for t in transforms]),
                            log_time=self.now_ns())

    def close(self):
        self.server.stop()


class StopSignals:
    """SIGINT and SIGTERM only ask the node to stop; main() then takes it down in order."""

    def __init__(self):
        self.received = None
        for number in (signal.SIGINT, signal.SIGTERM):
            signal.signal(number, self._record)

    def _record(self, number, _frame):
        self.received = signal.Signals(number).name


def main(args=None):
    """Spin the node; exit code 2 if its parameters are refused or the port cannot be bound, 0 on SIGINT."""
    stop = StopSignals()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = LiveViewNode()
    except (ValueError, RuntimeError, OSError, rclpy.exceptions.ParameterException) as error:
        print(f'live_view: refusing to start: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    if node.executor_kind == 'events':
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    else:
        executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while stop.received is None:
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    finally:
        node.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
