"""Every nao_foql_msgs message, a nav_msgs/Path and the PlanPath service cross two OS processes intact."""
import copy
from pathlib import Path

import pytest
from geometry_msgs.msg import Point
from nao_foql_msgs.srv import PlanPath

from msgfill import fill
from rosgraph import message_class

MSG_DIR = Path(__file__).resolve().parents[2] / 'ros2_ws/src/nao_foql_msgs/msg'
PROJECT_MESSAGES = sorted(f'nao_foql_msgs/msg/{path.stem}' for path in MSG_DIR.glob('*.msg'))
MESSAGES = PROJECT_MESSAGES + ['nav_msgs/msg/Path']
PEER = str(Path(__file__).resolve().parent / 'echo_peer.py')


def test_every_project_message_is_covered():
    assert {'ObstacleAlert', 'LearningStats', 'Landmark', 'LandmarkArray', 'TrackingError'} <= {
        name.split('/')[-1] for name in PROJECT_MESSAGES}


@pytest.fixture
def peer(ros_graph):
    scripts = str(Path(__file__).resolve().parents[2] / 'scripts')
    ros_graph.env['PYTHONPATH'] = scripts + ':' + ros_graph.env.get('PYTHONPATH', '')
    return ros_graph.start('echo_peer', ['python', PEER, *MESSAGES])


@pytest.mark.parametrize('type_name', MESSAGES)
def test_message_round_trip(ros_graph, peer, type_name):
    msg_type = message_class(type_name)
    sent = fill(msg_type())
    assert sent != msg_type(), 'the filler must change the message'
    suffix = type_name.replace('/msg/', '_')
    publisher = ros_graph.node.create_publisher(msg_type, f'/echo_in/{suffix}', 10)
    received = ros_graph.subscribe(f'/echo_out/{suffix}', msg_type)
    ros_graph.spin_until(lambda: publisher.get_subscription_count() > 0, 20.0, f'the peer on /echo_in/{suffix}')
    # Discovery of the return leg can finish a little later than ours: resend
    # until the echo arrives (volatile QoS drops what is sent before matching).
    resend = ros_graph.node.create_timer(0.2, lambda: publisher.publish(sent))
    publisher.publish(sent)
    ros_graph.spin_until(lambda: received, 20.0, f'the echo on /echo_out/{suffix}')
    ros_graph.node.destroy_timer(resend)
    assert received[0] == sent


def test_plan_path_service_round_trip(ros_graph, peer):
    request = fill(PlanPath.Request())
    request.algorithm = 'foql'
    response = ros_graph.call(PlanPath, '/echo_plan', copy.deepcopy(request))
    assert response.success
    assert response.message == 'foql'
    assert response.stats.algorithm == 'foql'
    assert response.path.poses[0].pose == request.start
    assert [pose.pose.position for pose in response.path.poses[1:]] == request.obstacles + [request.goal]
    assert all(isinstance(pose.pose.position, Point) for pose in response.path.poses)
