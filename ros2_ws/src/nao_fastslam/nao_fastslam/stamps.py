"""Which messages of each input topic to use, by their stamps (no rclpy: stamps are integer nanoseconds).

A topic's messages are used only in stamp order: one stamped at or before the
last one accepted on that topic is a duplicate, a late arrival or the output
of a second publisher, and is dropped; it never resets the filter. Only a jump
back of the node's own clock (a simulator reset) restarts the estimate; the
history is then cleared so that the new, earlier stamps are accepted, and
until the next restart a message stamped more than the jump threshold ahead of
the clock is dropped too: it was sent before the jump.
"""


class StampOrder:
    """Last accepted stamp per topic; admit() says why a message is dropped, or None if it is used."""

    def __init__(self, max_lead_ns: int):
        self.max_lead_ns = max_lead_ns
        self._last = {}
        self._clock_jumped = False

    def admit(self, topic: str, stamp_ns: int, clock_ns: int) -> str | None:
        """None (and stamp_ns becomes the topic's last) if the message is used, else the reason it is dropped."""
        last = self._last.get(topic)
        if last is not None and stamp_ns <= last:
            kind = 'a duplicate' if stamp_ns == last else 'out of order'
            return (f'{topic} stamped {seconds(stamp_ns)}, not after the last one used ({seconds(last)}): '
                    f'{kind}, dropped')
        if self._clock_jumped and stamp_ns - clock_ns > self.max_lead_ns:
            return (f'{topic} stamped {seconds(stamp_ns)}, {(stamp_ns - clock_ns) * 1e-9:.3f} s ahead of the clock '
                    f'({seconds(clock_ns)}) since it jumped back: sent before the jump, dropped')
        self._last[topic] = stamp_ns
        return None

    def restart(self) -> None:
        """After the clock jumped back: forget every topic's last stamp and drop messages from before the jump."""
        self._last.clear()
        self._clock_jumped = True


def seconds(stamp_ns: int) -> str:
    return f'{stamp_ns // 10 ** 9}.{stamp_ns % 10 ** 9:09d} s'
