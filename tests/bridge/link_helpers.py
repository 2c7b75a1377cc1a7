"""What the bridge tests share: a recording listener, a polling wait, call names and beam indices."""
import threading
import time

import numpy as np

from nao_foql_sim.laser import LaserSpec

SPEC = LaserSpec()


def names_of(calls):
    """The 'Service.method' names of a fake NAOqi's call log entries."""
    return [call[1] for call in calls]


def beam_of(bearing, spec=SPEC):
    """The index of the beam a bearing (rad, base_link) rounds to in the simulator's scan geometry."""
    return round((bearing - spec.angle_min) / spec.angle_increment)


class Recorder:
    """The listener side of the link: keeps what it was given, thread-safely."""

    def __init__(self):
        self.lock = threading.Lock()
        self.odometry_samples, self.joint_states, self.scans, self.sonars, self.logs = [], [], [], [], []
        self.acquired = {'odometry': [], 'joint_state': [], 'scan': [], 'sonar': []}   # (arrival, acquired_at)

    def _acquired(self, kind, acquired_at):
        self.acquired[kind].append((time.monotonic(), acquired_at))

    def odometry(self, pose, twist, acquired_at):
        with self.lock:
            self.odometry_samples.append((time.monotonic(), pose, twist))
            self._acquired('odometry', acquired_at)

    def joint_state(self, names, positions, acquired_at):
        with self.lock:
            self.joint_states.append((tuple(names), np.array(positions)))
            self._acquired('joint_state', acquired_at)

    def scan(self, ranges, acquired_at):
        with self.lock:
            self.scans.append(ranges)
            self._acquired('scan', acquired_at)

    def sonar(self, left, right, acquired_at):
        with self.lock:
            self.sonars.append((left, right))
            self._acquired('sonar', acquired_at)

    def count(self, kind):
        with self.lock:
            return len(self.acquired[kind])

    def log(self, level, message):
        with self.lock:
            self.logs.append((level, message))

    def logged(self, text):
        with self.lock:
            return any(text in message for _, message in self.logs)


def wait_for(condition, timeout=10.0, what='the condition'):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out after {timeout} s waiting for {what}')
        time.sleep(0.01)
