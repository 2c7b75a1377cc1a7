"""scripts/replay_monitor.py: a recording replayed into the monitor as the node would have used it."""
import math

import pytest
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from mcap.writer import Writer
from nao_foql_msgs.msg import Yield
from rclpy.serialization import serialize_message
from sensor_msgs.msg import LaserScan

import replay_monitor
from nao_live_view.ros2_schema import message_definition

BEAMS = 241   # 240 degrees at 1 degree, as the simulated head laser


def stamped(msg, t, frame):
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9))
    msg.header.frame_id = frame
    return msg


def scan(t, value):
    msg = LaserScan(angle_min=-math.radians(120.0), angle_max=math.radians(120.0),
                    angle_increment=math.radians(1.0), range_min=0.02, range_max=5.6)
    msg.ranges = [value] * BEAMS
    return stamped(msg, t, 'laser')


def pose(t):
    msg = PoseWithCovarianceStamped()
    msg.pose.pose.orientation.w = 1.0
    return stamped(msg, t, 'map')


def recorded_yield(t, yielding):
    return stamped(Yield(yielding=yielding, points_in_way=0, closest_m=math.inf, reason='recorded' if yielding
                         else ''), t, 'map')


def write(path, messages):
    """An MCAP as bringup.py --record writes it (ros2msg schemas, CDR), messages (topic, type, msg) in order."""
    with open(path, 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros2', library='test')
        schemas, channels = {}, {}
        for n, (topic, type_name, msg) in enumerate(messages):
            if type_name not in schemas:
                schemas[type_name] = writer.register_schema(name=type_name, encoding='ros2msg',
                                                            data=message_definition(type_name).encode())
            if topic not in channels:
                channels[topic] = writer.register_channel(topic=topic, message_encoding='cdr',
                                                          schema_id=schemas[type_name])
            writer.add_message(channel_id=channels[topic], log_time=n, publish_time=n, data=serialize_message(msg))
        writer.finish()


@pytest.fixture
def recording(tmp_path):
    """A goal ahead; three blind scans (every beam NaN) then two of an empty room (every beam +inf), each with
    its pose; a sixth scan whose pose comes 0.6 s later (pose_timeout 0.5 s: the node drops it). The recorded
    /foql/yield says yielding for the first scan only."""
    goal = stamped(PoseStamped(), 0.5, 'map')
    goal.pose.position.x, goal.pose.orientation.w = 3.0, 1.0
    messages = [('/foql/goal', 'geometry_msgs/msg/PoseStamped', goal)]
    for k, t in enumerate((1.0, 1.1, 1.2, 1.3, 1.4)):
        messages += [('/scan', 'sensor_msgs/msg/LaserScan', scan(t, math.nan if k < 3 else math.inf)),
                     ('/slam/pose', 'geometry_msgs/msg/PoseWithCovarianceStamped', pose(t)),
                     ('/foql/yield', 'nao_foql_msgs/msg/Yield', recorded_yield(t, k == 0))]
    messages += [('/scan', 'sensor_msgs/msg/LaserScan', scan(2.0, math.inf)),
                 ('/slam/pose', 'geometry_msgs/msg/PoseWithCovarianceStamped', pose(2.6))]
    path = tmp_path / 'rec.mcap'
    write(path, messages)
    return path


def test_each_scan_paired_with_its_pose_is_replayed_beside_the_recorded_decision(recording):
    rows = list(replay_monitor.replay(recording, replay_monitor.settings()))
    assert [row.t for row in rows] == pytest.approx([1.0, 1.1, 1.2, 1.3, 1.4])   # 2.0's pose came too late
    assert [row.recorded for row in rows] == ['yield', '', '', '', '']
    # blind scans stand the robot until near_release_s (1.5 s) after the last one: all five
    assert [row.decision for row in rows] == ['yield'] * 5
    assert 'the scan is blind' in rows[0].reason
    assert rows[0].true_gap_m is None            # no simulator truth in this recording


def test_a_changed_parameter_is_replayed_with(recording):
    rows = list(replay_monitor.replay(recording, replay_monitor.settings(['blind_usable_fraction=0.0'])))
    assert [row.decision for row in rows] == [''] * 5


def test_an_unknown_parameter_is_refused_with_the_known_ones():
    with pytest.raises(SystemExit, match="no parameter 'blind_fraction'.*blind_usable_fraction"):
        replay_monitor.settings(['blind_fraction=0.0'])


def test_the_summary_counts_the_scans_decided_otherwise(recording, capsys):
    assert replay_monitor.main([str(recording), '--from', '1.05', '--to', '1.15']) == 0
    out, err = capsys.readouterr()
    assert '5 scans replayed, 4 decided otherwise than recorded' in err
    assert out.count('t=') == 1 and 't=   1.10' in out
