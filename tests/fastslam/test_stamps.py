"""StampOrder: which messages of each topic the node uses, by stamp (exact thresholds, in nanoseconds)."""
from nao_fastslam.stamps import StampOrder

SECOND = 10 ** 9


def test_each_topic_is_used_in_strict_stamp_order():
    order = StampOrder(max_lead_ns=SECOND)
    assert order.admit('/scan', 5 * SECOND, clock_ns=0) is None
    assert order.admit('/scan', 5 * SECOND, clock_ns=0) == (
        '/scan stamped 5.000000000 s, not after the last one used (5.000000000 s): a duplicate, dropped')
    assert 'out of order' in order.admit('/scan', 5 * SECOND - 20_000_000, clock_ns=0)
    assert order.admit('/scan', 5 * SECOND + 1, clock_ns=0) is None
    assert order.admit('/odom', 1 * SECOND, clock_ns=0) is None, 'topics are independent'


def test_stamps_ahead_of_the_clock_are_used_until_the_clock_jumps_back():
    """Before the first /clock every stamp is ahead of a clock at 0: that is no reason to drop anything."""
    order = StampOrder(max_lead_ns=SECOND)
    assert order.admit('/scan', 100 * SECOND, clock_ns=0) is None


def test_after_a_jump_back_earlier_stamps_are_used_and_those_from_before_the_jump_dropped():
    order = StampOrder(max_lead_ns=SECOND)
    assert order.admit('/scan', 4 * SECOND, clock_ns=4 * SECOND) is None
    order.restart()
    clock = SECOND // 10
    assert order.admit('/scan', clock + SECOND + 1, clock_ns=clock) == (
        '/scan stamped 1.100000001 s, 1.000 s ahead of the clock (0.100000000 s) since it jumped back: '
        'sent before the jump, dropped')
    assert order.admit('/scan', clock + SECOND, clock_ns=clock) is None, 'exactly max_lead ahead is used'
    assert order.admit('/odom', clock, clock_ns=clock) is None
