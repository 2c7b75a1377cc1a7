#!/usr/bin/env python3
"""Print the messages of one topic as YAML, like `ros2 topic echo` (which is not on PyPI).

    python scripts/topic_echo.py /foql/path [--count N] [--domain-id N]

It waits for the topic to appear, finds its type in the graph and subscribes
with QoS matching the publishers, so a latched topic such as /foql/path prints
its current value even when it was published before this started.
"""
import argparse
import os
import sys
import time

from venv_bootstrap import ensure_venv

ensure_venv()

import rclpy  # noqa: E402
import yaml  # noqa: E402

from mcap_recorder import subscription_qos  # noqa: E402
from rosgraph_types import message_class, message_to_dict  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('topic')
    parser.add_argument('--count', type=int, help='exit after this many messages')
    parser.add_argument('--timeout', type=float, default=30.0, help='seconds to wait for the topic to appear')
    parser.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 42, as bringup)')
    args = parser.parse_args()
    domain_id = args.domain_id if args.domain_id is not None else int(os.environ.get('ROS_DOMAIN_ID', 42))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rclpy.init(domain_id=domain_id)
    node = rclpy.create_node('topic_echo')
    deadline = time.monotonic() + args.timeout
    infos = []
    while not infos:
        if time.monotonic() > deadline:
            sys.exit(f'topic_echo: no publisher on {args.topic} after {args.timeout:.0f} s (domain {domain_id})')
        rclpy.spin_once(node, timeout_sec=0.1)
        infos = node.get_publishers_info_by_topic(args.topic)
    printed = 0

    def show(message):
        nonlocal printed
        print(yaml.safe_dump(message_to_dict(message), sort_keys=False, default_flow_style=False) + '---', flush=True)
        printed += 1

    node.create_subscription(message_class(infos[0].topic_type), args.topic, show, subscription_qos(infos))
    try:
        while args.count is None or printed < args.count:
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
