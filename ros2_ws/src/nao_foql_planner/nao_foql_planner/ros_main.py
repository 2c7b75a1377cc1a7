"""The `main()` of this package's nodes: init, refuse bad parameters with a clear message, spin, stop in order.

SIGINT and SIGTERM only ask the node to stop. rclpy's own handlers shut the
context down inside the signal, so a callback that is publishing at that moment
fails ("publisher's context is invalid") and the node exits 1 with a traceback;
and a process that dies before its node is destroyed leaves its Fast DDS
shared-memory segments behind (the participant goes with the context's last
node). So the signal is only recorded, the executor spins in short slices,
and the node is destroyed before rclpy shuts down.

(The other node packages carry their own few lines for this: packages meet only
on topics and import nothing from each other.)
"""
import signal
import sys

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

SPIN_PERIOD_S = 0.1
"""The longest a stop signal waits to be noticed [s, wall]."""


def run_node(node_class, name, args=None):
    """Create node_class() and spin it until SIGINT/SIGTERM (exit 0); exit code 2 if its parameters are refused."""
    received = []
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda number, _frame: received.append(number))
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = node_class()
    except (ValueError, rclpy.exceptions.ParameterException) as error:
        print(f'{name}: refusing to start: {error}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not received:
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
