"""The `main()` of this package's nodes: init, refuse bad parameters with a clear message, spin, shut down.

(The other node packages carry their own few lines for this: packages meet only
on topics and import nothing from each other.)
"""
import sys

import rclpy
from rclpy.executors import ExternalShutdownException


def run_node(node_class, name, args=None):
    """Create node_class() and spin it; exit code 2 if its parameters are refused."""
    rclpy.init(args=args)
    try:
        node = node_class()
    except (ValueError, rclpy.exceptions.ParameterException) as error:
        print(f'{name}: refusing to start: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
