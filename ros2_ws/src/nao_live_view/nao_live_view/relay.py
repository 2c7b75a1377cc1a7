"""Which graph topics the live view relays: bookkeeping over periodic graph look-ups (no rclpy).

Every look-up gives {topic: (types, publisher count)}. A topic is relayed while it has publishers and
exactly one type; TopicTable.update() says what changed since the last look-up, as events for the node to
act on and log: a new topic, a topic whose type changed, a topic with two types (not relayed, said once
per set of types), a topic that vanished (no publisher any more), a topic the live view serves itself.
"""
from dataclasses import dataclass

ADVERTISE, RETYPE, CONFLICT, VANISH, RESERVED = 'advertise', 'retype', 'conflict', 'vanish', 'reserved'


@dataclass(frozen=True)
class Event:
    kind: str
    topic: str
    type_name: str | None = None     # the type relayed (advertise, retype)
    types: tuple = ()                # every type seen (conflict)


class TopicTable:
    """The topics relayed ({topic: type}) and what a new graph look-up changes."""

    def __init__(self, reserved=()):
        self.relayed = {}
        self._reserved = set(reserved)
        self._said = {}              # topic -> the conflict or reservation already reported

    def update(self, graph):
        """graph: {topic: (types, publisher_count)}. Returns the events, in topic order; relayed is updated."""
        events = []
        for topic in sorted(set(graph) | set(self.relayed)):
            types, publishers = graph.get(topic, ((), 0))
            types = tuple(sorted(types))
            current = self.relayed.get(topic)
            if topic in self._reserved:
                if publishers and self._said.get(topic) != types:
                    self._said[topic] = types
                    events.append(Event(RESERVED, topic, types=types))
                continue
            if not publishers:
                if current is not None:
                    del self.relayed[topic]
                    events.append(Event(VANISH, topic, current))
                self._said.pop(topic, None)
                continue
            if len(types) != 1:
                if current is not None:
                    del self.relayed[topic]
                    events.append(Event(VANISH, topic, current))
                if self._said.get(topic) != types:
                    self._said[topic] = types
                    events.append(Event(CONFLICT, topic, types=types))
                continue
            self._said.pop(topic, None)
            if current is None:
                self.relayed[topic] = types[0]
                events.append(Event(ADVERTISE, topic, types[0]))
            elif current != types[0]:
                self.relayed[topic] = types[0]
                events.append(Event(RETYPE, topic, types[0], types=(current,)))
        return events
