"""How fast nao_sim runs at real_time_factor 0 in lockstep with a velocity source in another process.

`bench_lockstep()` starts the simulator node as a process and plays the
controller in this one: a /cmd_vel each time the /clock it receives passes the
next 0.1 s tick (the command period), sent at once. In lockstep the
simulator can run no further than 0.1 s of sim time beyond the last command,
so the figure is the real-time factor that the round trip /clock -> command
-> simulator allows; `free_real_time_factor` is the same node with lockstep
off and nothing commanding, the simulator's own ceiling with its topics.
Each run measures sim time / wall time over sim_seconds from the first
command (or the first /clock); figures are medians over runs.
"""
import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMAND_PERIOD_S = 0.1
BENCH_DOMAIN_ID = 101
"""Outside the ids 1-100 the tests claim; the highest id whose ports stay below Linux's ephemeral range."""


def _sim_time(stamp):
    return stamp.sec + 1e-9 * stamp.nanosec


def _measure(env, log_dir, lockstep, sim_seconds, timeout_s):
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    log = open(Path(log_dir) / f'nao_sim_lockstep_{lockstep}.log', 'wb')
    sim = subprocess.Popen([sys.executable, '-m', 'nao_foql_sim.sim_node', '--ros-args', '-p', 'real_time_factor:=0.0',
                            '-p', f'lockstep:={str(lockstep).lower()}'],
                           env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    context = Context()
    rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
    try:
        node = rclpy.create_node('lockstep_bench', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        commands = node.create_publisher(Twist, '/cmd_vel', 10)
        state = {'next_tick': None, 'start': None, 'now': None}

        def on_clock(msg):
            now, wall = _sim_time(msg.clock), time.monotonic()
            state['now'] = (now, wall)
            if not lockstep:
                state['start'] = state['start'] or (now, wall)
                return
            if state['next_tick'] is None:
                state['next_tick'] = math.ceil(now / COMMAND_PERIOD_S - 1e-9) * COMMAND_PERIOD_S
            if now >= state['next_tick'] - 1e-9 and node.count_subscribers('/cmd_vel') > 0:
                commands.publish(Twist())
                state['start'] = state['start'] or (now, wall)
                state['next_tick'] = math.floor(now / COMMAND_PERIOD_S + 1e-9) * COMMAND_PERIOD_S + COMMAND_PERIOD_S

        node.create_subscription(Clock, '/clock', on_clock, QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        deadline = time.monotonic() + timeout_s
        while not (state['start'] and state['now'][0] >= state['start'][0] + sim_seconds):
            if time.monotonic() > deadline or sim.poll() is not None:
                raise RuntimeError(f'nao_sim did not run {sim_seconds} s of sim time within {timeout_s} s '
                                   f'(exit code {sim.poll()}); see {log.name}')
            executor.spin_once(timeout_sec=0.05)
        (sim_start, wall_start), (sim_end, wall_end) = state['start'], state['now']
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        sim.send_signal(signal.SIGINT)
        try:
            sim.wait(timeout=20.0)
        except subprocess.TimeoutExpired:
            sim.kill()
            sim.wait()
        log.close()
    return (sim_end - sim_start) / (wall_end - wall_start)


def bench_lockstep(runs: int = 3, sim_seconds: float = 20.0, domain_id: int = BENCH_DOMAIN_ID,
                   timeout_s: float = 120.0) -> dict:
    with tempfile.TemporaryDirectory(prefix='nao_foql_lockstep_bench_') as log_dir:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                   ROS_LOG_DIR=log_dir)
        lockstep = [_measure(env, log_dir, True, sim_seconds, timeout_s) for _ in range(runs)]
        free = [_measure(env, log_dir, False, sim_seconds, timeout_s) for _ in range(runs)]
    return {
        'lockstep_real_time_factor': statistics.median(lockstep),
        'lockstep_real_time_factor_min': min(lockstep),
        'free_real_time_factor': statistics.median(free),
        'command_period_s': COMMAND_PERIOD_S,
        'runs': runs,
        'sim_seconds_per_run': sim_seconds,
    }


if __name__ == '__main__':
    import json
    print(json.dumps(bench_lockstep(), indent=2))
