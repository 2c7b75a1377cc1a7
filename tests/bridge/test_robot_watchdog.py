"""The watchdog that runs on the robot (robot/nao_foql_watchdog.py): its rule, and a walk it stops when the link dies."""
import importlib.util
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fake_naoqi import InProcessFakeNaoqi
from link_helpers import Recorder, wait_for
from nao_foql_sim.naoqi_link import HEARTBEAT_KEY, WATCHDOG_SERVICE

SCRIPT = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'src' / 'nao_foql_sim' / 'robot' / 'nao_foql_watchdog.py'
_spec = importlib.util.spec_from_file_location('nao_foql_watchdog', SCRIPT)
watchdog = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(watchdog)


def test_the_script_and_the_bridge_agree_on_the_key_and_the_service():
    assert (watchdog.HEARTBEAT_KEY, watchdog.SERVICE_NAME) == (HEARTBEAT_KEY, WATCHDOG_SERVICE)


def test_it_stops_once_when_the_beats_stop_for_the_timeout_and_not_a_moment_before():
    watch = watchdog.HeartbeatWatch(0.5)
    assert not watch.should_stop(100.0)           # never armed: no bridge ever beat
    watch.beat(None, 100.0)
    assert not watch.should_stop(200.0)
    watch.beat(1, 10.0)
    watch.beat(1, 10.3)                           # the same value again is no beat
    assert not watch.should_stop(10.49)
    assert watch.should_stop(10.5)                # exactly the timeout: stale
    assert not watch.should_stop(11.0)            # once per stale spell
    watch.beat(2, 12.0)                           # the bridge is back: armed again
    assert not watch.should_stop(12.4)
    assert watch.should_stop(12.6)
    with pytest.raises(ValueError, match='timeout'):
        watchdog.HeartbeatWatch(0.0)


@pytest.fixture
def robot_with_watchdog(tmp_path):
    """A fake NAO behind a 20 ms link, with the watchdog running on the robot's side of it."""
    fake = InProcessFakeNaoqi(round_trip_s=0.02)
    robot_url = f'tcp://127.0.0.1:{fake.robot_port}'
    log = open(tmp_path / 'watchdog.log', 'w+')
    process = subprocess.Popen([sys.executable, str(SCRIPT), '--url', robot_url, '--timeout', '0.5',
                                '--listen', 'tcp://127.0.0.1:0'], stdout=log, stderr=subprocess.STDOUT)
    try:
        wait_for(lambda: 'watching' in (tmp_path / 'watchdog.log').read_text(), 20.0, 'the watchdog to start')
        yield fake, tmp_path / 'watchdog.log'
    finally:
        process.terminate()
        process.wait(timeout=10)
        log.close()
        fake.close()


def test_a_walk_whose_link_dies_is_stopped_by_the_watchdog_on_the_robot(robot_with_watchdog, make_link):
    fake, log = robot_with_watchdog
    recorder = Recorder()
    link = make_link(fake, recorder)
    link.connect()
    link.start()
    assert recorder.logged(f'the on-robot watchdog ({WATCHDOG_SERVICE}) runs')
    deadline = time.monotonic() + 0.5
    while time.monotonic() < deadline:
        link.command(0.1, 0.0, 0.0)
        time.sleep(0.05)
    assert any(fake.nao.state()['velocity'])
    fake.relay.close()   # Wi-Fi gone: nothing more reaches the robot, the bridge cannot stop it
    cut_at = time.monotonic()
    wait_for(lambda: not any(fake.nao.state()['velocity']), 5.0, 'the watchdog stop')
    stop = next(call for call in fake.nao.call_log() if call[1] == 'ALMotion.stopMove' and call[0] > cut_at)
    assert 0.3 < stop[0] - cut_at < 1.0   # the 0.5 s timeout after the last beat (10 Hz), plus one 50 ms poll
    wait_for(lambda: 'no heartbeat from the bridge for 0.50 s: stopMove (walking: True)' in log.read_text(), 5.0,
             'the watchdog saying why')


def test_without_a_watchdog_the_bridge_warns_that_a_lost_link_cannot_stop_the_robot(fake_robot, make_link):
    recorder = Recorder()
    make_link(fake_robot, recorder).connect()
    assert recorder.logged('no on-robot watchdog (NaoFoqlWatchdog) on the robot: if the link dies')
