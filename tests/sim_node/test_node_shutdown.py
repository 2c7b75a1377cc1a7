"""nao_sim and nao_bridge stop cleanly on SIGINT and SIGTERM: exit 0, no traceback, no abort, no leaked Fast DDS shm.

Fast DDS keeps a participant's shared memory in /dev/shm (fastrtps_*, with
sem.fastrtps_* semaphores and *_el lock files). A process killed or aborted
before its participant is destroyed leaves them behind. The entries a node
created are those it has mapped or open while it runs that did not exist
before it started; after its exit none of them may be left unless a live
process uses it: this test's own participant writes to the node's ports (a
port segment goes with its last user), and the ports from 7000 up are shared
by every Fast DDS process on the machine, whatever its domain, so another
test may take a port over as soon as the node has let it go.
"""
import os
import signal
from pathlib import Path

import pytest
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from bridge.fake_naoqi import start_fake_naoqi

SHM = Path('/dev/shm')


def fast_dds_entries():
    return {entry.name for entry in SHM.iterdir() if 'fastrtps' in entry.name}


def entries_in_use(pid):
    """The /dev/shm Fast DDS entries process pid has mapped or open."""
    names = set()
    for line in Path(f'/proc/{pid}/maps').read_text().splitlines():
        path = line.split()[-1]
        if path.startswith(str(SHM) + '/') and 'fastrtps' in path:
            names.add(Path(path).name)
    for fd in Path(f'/proc/{pid}/fd').iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue   # closed meanwhile
        if target.startswith(str(SHM) + '/') and 'fastrtps' in target:
            names.add(Path(target).name)
    return names


def entries_in_use_by_any_process():
    names = set()
    for proc in Path('/proc').iterdir():
        if proc.name.isdigit():
            try:
                names |= entries_in_use(proc.name)
            except OSError:
                continue   # gone meanwhile, or not ours to read
    return names


def stop_and_check(graph, process, signal_number, existing_before):
    created = entries_in_use(process.pid) - existing_before
    assert any(not name.startswith('sem.') and not name.endswith('_el') for name in created), \
        f'{process.name} created no shared-memory segment of its own: {sorted(created)}'
    process.popen.send_signal(signal_number)
    process.may_exit = True
    assert graph.wait_for_exit(process, timeout=20.0) == 0, process.log_tail(60)
    log = Path(process.log_path).read_text(errors='replace')
    assert 'Traceback' not in log and 'terminate called' not in log, log[-3000:]
    left = sorted(name for name in created - entries_in_use_by_any_process() if (SHM / name).exists())
    assert not left, f'{process.name} left its Fast DDS shared memory behind: {left}'
    return log


@pytest.mark.parametrize('signal_number', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_nao_sim_exits_0_and_leaves_no_shared_memory(ros_graph, signal_number):
    existing = fast_dds_entries()
    sim = ros_graph.start_module('nao_sim', 'nao_foql_sim.sim_node')
    ros_graph.wait_for_messages('/clock', Clock, count=5, timeout=30.0)
    ros_graph.wait_for_messages('/odom', Odometry)
    stop_and_check(ros_graph, sim, signal_number, existing)


def test_nao_sim_stops_while_the_lockstep_holds_the_clock(ros_graph):
    """One command, then none for a minute: the simulation thread waits for the next; a signal still ends it."""
    existing = fast_dds_entries()
    sim = ros_graph.start_module('nao_sim', 'nao_foql_sim.sim_node', '--ros-args', '-p', 'lockstep_wait_s:=60.0')
    commands = ros_graph.node.create_publisher(Twist, '/cmd_vel', 10)
    ros_graph.wait_for_subscriber('/cmd_vel', timeout=30.0)
    commands.publish(Twist())
    ros_graph.spin_until(lambda: 'lockstep: /clock now runs' in sim.log_tail(50), 30.0, 'the lockstep to start')
    stop_and_check(ros_graph, sim, signal.SIGINT, existing)


@pytest.mark.parametrize('signal_number', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_nao_bridge_exits_0_and_leaves_no_shared_memory(ros_graph, tmp_path, signal_number):
    fake = start_fake_naoqi(tmp_path)
    try:
        existing = fast_dds_entries()
        odometry = ros_graph.subscribe('/odom', Odometry)
        bridge = ros_graph.start_module('nao_bridge', 'nao_foql_sim.nao_bridge_node', '--ros-args',
                                        '-p', 'nao_ip:=127.0.0.1', '-p', f'nao_port:={fake.port}')
        ros_graph.spin_until(lambda: len(odometry) >= 3, 30.0, '/odom from the bridge')
        log = stop_and_check(ros_graph, bridge, signal_number, existing)
        assert 'robot stopped for shutdown' in log
        assert fake.calls()[-3:][0][1] == 'ALMotion.stopMove'
    finally:
        fake.stop()
