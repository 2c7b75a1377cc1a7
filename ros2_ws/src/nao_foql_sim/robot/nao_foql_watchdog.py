#!/usr/bin/env python
# -*- coding: utf-8 -*-
"""nao_foql watchdog: runs ON the NAO and stops its walk when the bridge's heartbeat goes stale.

ALMotion.move has no timeout of its own, and nothing shows NAOqi stopping a
walk when the client that started it disconnects. So a bridge that loses
Wi-Fi mid-walk cannot stop the robot. This script runs on the robot itself,
next to NAOqi: it reads the counter the bridge writes to ALMemory
("NaoFoql/Bridge/Heartbeat", 10 times a second by default) and, once the
counter has not changed for --timeout seconds while a walk is active, calls
ALMotion.stopMove. It arms itself on the first beat it sees, so it does
nothing before a bridge has connected, and re-arms when the beats come back.

It registers itself as the NAOqi service "NaoFoqlWatchdog" (status() returns
a dict), so the bridge can say at start whether a watchdog is running.

Written for the qi Python SDK of NAOqi 2.1-2.8 on the robot (Python 2.7) and
for libqi-python 3 (Python 3): only `qi` and the standard library. Deploy and
run (docs/nao_bridge.md):

    scp nao_foql_watchdog.py nao@<robot>:/home/nao/
    ssh nao@<robot> 'nohup python /home/nao/nao_foql_watchdog.py > /tmp/nao_foql_watchdog.log 2>&1 &'
"""
from __future__ import print_function

import argparse
import sys
import threading
import time

import qi

HEARTBEAT_KEY = 'NaoFoql/Bridge/Heartbeat'
SERVICE_NAME = 'NaoFoqlWatchdog'


def _now():
    """A clock that does not jump with the wall clock where there is one (Python 2.7 has no monotonic)."""
    return time.monotonic() if hasattr(time, 'monotonic') else time.time()


class HeartbeatWatch(object):
    """The decision, apart from NAOqi: feed it beats and ask whether to stop (times in seconds)."""

    def __init__(self, timeout_s):
        if not timeout_s > 0:
            raise ValueError('timeout must be > 0 s, got %r' % (timeout_s,))
        self.timeout_s = float(timeout_s)
        self.armed = False
        self.fired = False
        self._last_value = None
        self._last_change = None

    def beat(self, value, now):
        """The heartbeat key read at `now` (None: the key does not exist yet)."""
        if value is None:
            return
        if value != self._last_value:
            self._last_value, self._last_change = value, now
            self.armed, self.fired = True, False

    def should_stop(self, now):
        """True once per stale spell: the beats stopped for timeout_s after at least one was seen."""
        if self.armed and not self.fired and now - self._last_change >= self.timeout_s:
            self.fired = True
            return True
        return False

    def age(self, now):
        return None if self._last_change is None else now - self._last_change


class NaoFoqlWatchdog(object):
    """The NAOqi service: a thread polls ALMemory and calls ALMotion.stopMove on a stale heartbeat."""

    def __init__(self, session, timeout_s, period_s, log=print):
        self._memory = session.service('ALMemory')
        self._motion = session.service('ALMotion')
        self._watch = HeartbeatWatch(timeout_s)
        self._period_s = period_s
        self._log = log
        self._stops = 0
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name='nao_foql_watchdog')
        self._thread.daemon = True

    def start(self):
        self._thread.start()

    def stop(self):
        self._stopping.set()
        self._thread.join(5.0)

    @qi.bind(qi.Dynamic, ())
    def status(self):
        now = _now()
        age = self._watch.age(now)
        return {'armed': self._watch.armed, 'timeout_s': self._watch.timeout_s, 'stops': self._stops,
                'heartbeat_age_s': -1.0 if age is None else age}

    def _read(self):
        try:
            return self._memory.getData(HEARTBEAT_KEY)
        except RuntimeError:
            return None   # no bridge has written a beat since NAOqi started

    def _run(self):
        while not self._stopping.is_set():
            now = _now()
            self._watch.beat(self._read(), now)
            if self._watch.should_stop(now):
                self._stops += 1
                try:
                    walking = self._motion.moveIsActive()
                    self._motion.stopMove()
                    self._log('nao_foql watchdog: no heartbeat from the bridge for %.2f s: stopMove (walking: %s)'
                              % (self._watch.timeout_s, walking))
                except RuntimeError as error:
                    self._log('nao_foql watchdog: stopMove failed: %s' % (error,))
            self._stopping.wait(self._period_s)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--url', default='tcp://127.0.0.1:9559', help="NAOqi's address (on the robot: localhost)")
    parser.add_argument('--timeout', type=float, default=0.5,
                        help='seconds without a new beat before the walk is stopped (default 0.5)')
    parser.add_argument('--period', type=float, default=0.05, help='seconds between heartbeat reads (default 0.05)')
    parser.add_argument('--listen', default='tcp://0.0.0.0:0',
                        help='where the status service listens (default: every interface, any free port)')
    args = parser.parse_args(argv)
    if not (args.timeout > 0 and args.period > 0):
        parser.error('--timeout and --period must be > 0')
    qi.logging.setLevel(qi.logging.ERROR)
    session = qi.Session()
    session.connect(args.url)
    session.listen(args.listen)
    watchdog = NaoFoqlWatchdog(session, args.timeout, args.period)
    service_id = session.registerService(SERVICE_NAME, watchdog)
    watchdog.start()
    print('nao_foql watchdog: watching %s (stop after %.2f s without a beat), service %s'
          % (HEARTBEAT_KEY, args.timeout, SERVICE_NAME))
    sys.stdout.flush()
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        watchdog.stop()
        session.unregisterService(service_id)
        session.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
