"""A small client of the Foxglove WebSocket protocol (subprotocol foxglove.sdk.v1), for the tests and the bench.

It does what Foxglove does when it opens a connection: reads serverInfo and
the advertised channels (kept up to date through advertise/unadvertise),
subscribes to channels by topic and receives their binary messages
(opcode 0x01, uint32 subscription id, uint64 log time, payload; little
endian). The payload of a ros2msg/cdr channel is the CDR message as the
publisher serialized it (rclpy.serialization.deserialize_message reads it).
"""
import json
import socket
import struct
import time
from urllib.parse import urlparse
from dataclasses import dataclass

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = 'foxglove.sdk.v1'
MESSAGE_DATA = 0x01
_HEADER = struct.Struct('<BIQ')


@dataclass
class Message:
    topic: str
    log_time_ns: int
    payload: bytes
    received_ns: int        # time.time_ns() when it arrived


class FoxgloveClient:
    def __init__(self, url, timeout=20.0, retry=True, receive_buffer=None):
        """Connect to url; with retry, keep trying until timeout (a client started before the server).

        receive_buffer: SO_RCVBUF of the socket [bytes], small to make a client that stops reading fall
        behind sooner.
        """
        deadline = time.monotonic() + timeout
        host, port = urlparse(url).hostname, urlparse(url).port
        while True:
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            if receive_buffer:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer)
            try:
                sock.settimeout(timeout)
                sock.connect((host, port))
                self.ws = connect(url, sock=sock, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=timeout, legacy=True,
                                  close_timeout=1.0)
                break
            except (ConnectionRefusedError, OSError):
                sock.close()
                if not retry or time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        self.sock = sock
        self.server_info = None
        self.channels = {}          # topic -> the advertised channel (id, topic, encoding, schemaName, schema...)
        self._subscriptions = {}    # subscription id -> topic
        self._next_id = 1
        self.pending = []           # data messages received while waiting for something else

    def _handle(self, frame):
        if isinstance(frame, str):
            message = json.loads(frame)
            if message.get('op') == 'serverInfo':
                self.server_info = message
            elif message.get('op') == 'advertise':
                for channel in message['channels']:
                    self.channels[channel['topic']] = channel
            elif message.get('op') == 'unadvertise':
                gone = set(message['channelIds'])
                self.channels = {t: c for t, c in self.channels.items() if c['id'] not in gone}
            return None
        opcode, subscription, log_time = _HEADER.unpack_from(frame)
        if opcode != MESSAGE_DATA or subscription not in self._subscriptions:
            return None
        return Message(self._subscriptions[subscription], log_time, bytes(frame[_HEADER.size:]), time.time_ns())

    def poll(self, timeout):
        """Handle one frame (None on timeout or a control frame); a data frame is returned as a Message."""
        try:
            frame = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return None
        return self._handle(frame)

    def wait_for(self, condition, timeout, what):
        """Read frames until condition() holds (data frames are kept in pending); TimeoutError naming what."""
        deadline = time.monotonic() + timeout
        while not condition():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f'timed out after {timeout:.0f} s waiting for {what}; advertised: '
                                   f'{sorted(self.channels)}')
            message = self.poll(min(remaining, 0.5))
            if message is not None:
                self.pending.append(message)

    def wait_for_channels(self, topics, timeout=30.0):
        self.wait_for(lambda: set(topics) <= set(self.channels), timeout, f'channels {sorted(topics)}')
        return {topic: self.channels[topic] for topic in topics}

    def subscribe(self, *topics):
        subscriptions = []
        for topic in topics:
            subscriptions.append({'id': self._next_id, 'channelId': self.channels[topic]['id']})
            self._subscriptions[self._next_id] = topic
            self._next_id += 1
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subscriptions}))

    def unsubscribe_all(self):
        self.ws.send(json.dumps({'op': 'unsubscribe', 'subscriptionIds': list(self._subscriptions)}))
        self._subscriptions = {}

    def messages(self, topic, count, timeout=30.0):
        """The first `count` messages on topic (from pending first)."""
        found = [m for m in self.pending if m.topic == topic]
        self.pending = [m for m in self.pending if m.topic != topic]
        deadline = time.monotonic() + timeout
        while len(found) < count:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f'{len(found)} of {count} messages on {topic} after {timeout:.0f} s')
            message = self.poll(min(remaining, 0.5))
            if message is None:
                continue
            (found if message.topic == topic else self.pending).append(message)
        self.pending.extend(found[count:])
        return found[:count]

    def drop(self):
        """Vanish without a goodbye: the TCP connection reset, as a killed client leaves it."""
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack('ii', 1, 0))
        self.sock.close()

    def close(self):
        try:
            self.ws.close()
        except ConnectionClosed:
            pass
