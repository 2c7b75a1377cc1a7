"""Which topics the live view relays (nao_live_view.relay.TopicTable) as the graph changes."""
from nao_live_view.relay import ADVERTISE, CONFLICT, RESERVED, RETYPE, VANISH, TopicTable

SCAN = 'sensor_msgs/msg/LaserScan'
STRING = 'std_msgs/msg/String'


def kinds(events):
    return [(event.kind, event.topic) for event in events]


def test_topics_with_publishers_and_one_type_are_relayed_and_late_ones_join():
    table = TopicTable()
    assert kinds(table.update({'/scan': ([SCAN], 1), '/only_subscribed': ([STRING], 0)})) == [(ADVERTISE, '/scan')]
    assert table.update({'/scan': ([SCAN], 1)}) == []
    assert kinds(table.update({'/scan': ([SCAN], 1), '/late': ([STRING], 2)})) == [(ADVERTISE, '/late')]
    assert table.relayed == {'/scan': SCAN, '/late': STRING}


def test_a_vanished_topic_is_closed_and_comes_back():
    table = TopicTable()
    table.update({'/scan': ([SCAN], 1)})
    assert kinds(table.update({'/scan': ([SCAN], 0)})) == [(VANISH, '/scan')]
    assert table.update({}) == []
    assert kinds(table.update({'/scan': ([SCAN], 1)})) == [(ADVERTISE, '/scan')]


def test_two_types_on_one_topic_relay_neither_and_are_said_once():
    table = TopicTable()
    table.update({'/x': ([STRING], 1)})
    events = table.update({'/x': ([STRING, SCAN], 2)})
    assert kinds(events) == [(VANISH, '/x'), (CONFLICT, '/x')]
    assert events[1].types == tuple(sorted([STRING, SCAN]))
    assert table.update({'/x': ([STRING, SCAN], 2)}) == []
    assert '/x' not in table.relayed
    assert kinds(table.update({'/x': ([SCAN], 1)})) == [(ADVERTISE, '/x')]


def test_a_retyped_topic_is_re_advertised_with_the_new_type():
    table = TopicTable()
    table.update({'/x': ([STRING], 1)})
    events = table.update({'/x': ([SCAN], 1)})
    assert kinds(events) == [(RETYPE, '/x')] and events[0].type_name == SCAN and table.relayed['/x'] == SCAN


def test_the_live_views_own_channel_is_not_relayed_from_the_graph():
    table = TopicTable(reserved=['/tf'])
    assert kinds(table.update({'/tf': (['tf2_msgs/msg/TFMessage'], 1)})) == [(RESERVED, '/tf')]
    assert table.update({'/tf': (['tf2_msgs/msg/TFMessage'], 1)}) == []
    assert table.relayed == {}
