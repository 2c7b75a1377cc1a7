"""A peer process for round-trip tests: echoes messages and answers PlanPath.

Usage: python echo_peer.py TYPE [TYPE ...]   (TYPE like nao_foql_msgs/msg/Landmark)
For each TYPE it republishes what arrives on /echo_in/<pkg>_<Name> to
/echo_out/<pkg>_<Name>. It serves /echo_plan (PlanPath) with a response built
from the request, so the test can check both directions of the service.
"""
import sys

import rclpy
from geometry_msgs.msg import PoseStamped
from nao_foql_msgs.srv import PlanPath
from rclpy.executors import ExternalShutdownException

from rosgraph_types import message_class


def topic_suffix(type_name):
    package, _, name = type_name.split('/')
    return f'{package}_{name}'


def plan_response(request, response):
    """A response that depends on every request field, so a lost field shows."""
    response.success = True
    response.message = request.algorithm
    response.path.header.frame_id = 'map'
    start = PoseStamped()
    start.header.frame_id = 'map'
    start.pose = request.start
    response.path.poses = [start]
    for point in request.obstacles + [request.goal]:
        waypoint = PoseStamped()
        waypoint.header.frame_id = 'map'
        waypoint.pose.position = point
        response.path.poses.append(waypoint)
    response.stats.algorithm = request.algorithm
    response.stats.path_steps = len(response.path.poses) - 1
    return response


def main():
    rclpy.init()
    node = rclpy.create_node('echo_peer')
    keep = []
    for type_name in sys.argv[1:]:
        msg_type = message_class(type_name)
        suffix = topic_suffix(type_name)
        publisher = node.create_publisher(msg_type, f'/echo_out/{suffix}', 10)
        keep.append(node.create_subscription(msg_type, f'/echo_in/{suffix}', publisher.publish, 10))
    node.create_service(PlanPath, '/echo_plan', plan_response)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
