"""nao_sim's clock against the commands: lockstep on /cmd_vel, the real-time fallback, and its runtime parameters.

The test probe plays the velocity source as the controller does: one /cmd_vel
each time the /clock it receives passes its next 0.1 s tick. It reads /clock
with depth 1, so it always sees the newest sim time (a simulator running
ahead shows up as a jump, not as a queue of old stamps).
"""
import math
import time

from geometry_msgs.msg import Twist
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

MODULE = 'nao_foql_sim.sim_node'
DT = 0.02          # the default control period
LEAD = 0.1         # the default command_lead_s, the controller's period
NEWEST_CLOCK = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)


def seconds(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def start_sim(graph, *params):
    args = ['--ros-args']
    for param in params:
        args += ['-p', param]
    return graph.start_module('nao_sim', MODULE, *args)


class CommandEcho:
    """A velocity source on /clock: a command at every 0.1 s tick of the sim time it receives."""

    def __init__(self, graph):
        self.graph = graph
        self.publisher = graph.node.create_publisher(Twist, '/cmd_vel', 10)
        self.responsive = True
        self.sent = []          # sim time seen when each command was sent
        self.clocks = []        # (sim time, wall time received, last command sent before it)
        self._next_tick = None
        graph.node.create_subscription(Clock, '/clock', self.on_clock, NEWEST_CLOCK)

    def on_clock(self, msg):
        now = seconds(msg.clock)
        self.clocks.append((now, time.monotonic(), self.sent[-1] if self.sent else None))
        if self._next_tick is None:   # a timer started now: its first tick is the next multiple of the period
            self._next_tick = math.ceil(now / LEAD - 1e-9) * LEAD
        if self.responsive and now >= self._next_tick - 1e-9:
            self.publisher.publish(Twist())
            self.sent.append(now)
            self._next_tick = math.floor(now / LEAD + 1e-9) * LEAD + LEAD

    def sim_time(self):
        return self.clocks[-1][0] if self.clocks else -1.0


def test_at_factor_0_the_clock_never_runs_more_than_the_lead_beyond_the_last_command(ros_graph):
    sim = start_sim(ros_graph, 'real_time_factor:=0.0')
    ros_graph.wait_for_subscriber('/cmd_vel', timeout=30.0)
    echo = CommandEcho(ros_graph)
    ros_graph.spin_until(lambda: 'lockstep: /clock now runs' in sim.log_tail(50), 30.0, 'the lockstep to start')
    start = len(echo.clocks)   # from here on the simulator has had a command
    ros_graph.spin_until(lambda: len(echo.clocks) > start and echo.sim_time() > echo.clocks[start][0] + 5.0, 60.0,
                         '5 s of sim time')
    in_lockstep = echo.clocks[start:]
    worst = max(now - last_command for now, _, last_command in in_lockstep)
    assert worst <= LEAD + DT + 1e-6, f'/clock ran {worst:.3f} s beyond the last command'
    sim_span = in_lockstep[-1][0] - in_lockstep[0][0]
    wall_span = in_lockstep[-1][1] - in_lockstep[0][1]
    assert sim_span > wall_span, f'{sim_span:.2f} s of sim time took {wall_span:.2f} s: not faster than real time'
    assert sim.log_tail(200).count('lockstep: /clock now runs') == 1


def test_without_any_command_the_clock_runs_at_real_time_at_most(ros_graph):
    sim = start_sim(ros_graph, 'real_time_factor:=0.0')
    clocks = []
    ros_graph.node.create_subscription(Clock, '/clock', lambda msg: clocks.append((seconds(msg.clock),
                                                                                  time.monotonic())), 10)
    ros_graph.spin_until(lambda: len(clocks) >= 100, 30.0, '100 /clock messages (2 s of sim time)')
    (sim_first, wall_first), (sim_last, wall_last) = clocks[0], clocks[-1]
    # The wall times are receipts: the first messages can come late, in a burst (a fresh clone's run: 1.98 s
    # of sim time in 1.79 s between receipts, 1.1x). As fast as possible, this sim runs 10x (1.98 s in 0.19 s).
    assert sim_last - sim_first <= 1.25 * (wall_last - wall_first) + 0.1, \
        'faster than real time with nothing commanding'
    assert 'no /cmd_vel yet: /clock runs at 1x real time' in sim.log_tail(50)


def test_when_the_commands_stop_the_clock_waits_lockstep_wait_s_then_runs_on_at_real_time(ros_graph):
    sim = start_sim(ros_graph, 'real_time_factor:=0.0', 'lockstep_wait_s:=0.5')
    ros_graph.wait_for_subscriber('/cmd_vel', timeout=30.0)
    echo = CommandEcho(ros_graph)
    ros_graph.spin_until(lambda: 'lockstep: /clock now runs' in sim.log_tail(50), 30.0, 'the lockstep to start')
    ros_graph.spin_until(lambda: echo.sim_time() > 1.0 + echo.clocks[0][0], 30.0, '1 s of sim time in lockstep')
    echo.responsive = False
    last_command = echo.sent[-1]
    stopped_at = time.monotonic()
    ros_graph.spin_until(lambda: echo.sim_time() > last_command + 1.0, 30.0, 'the clock to run on without commands')
    resumed = next(wall for now, wall, _ in echo.clocks if now > last_command + LEAD + DT + 1e-6)
    assert resumed - stopped_at >= 0.5 - 0.05, 'the clock went on before lockstep_wait_s without a command'
    after = [(now, wall) for now, wall, _ in echo.clocks if wall >= resumed]
    assert after[-1][0] - after[0][0] <= after[-1][1] - after[0][1] + 0.1, 'the fallback runs faster than real time'
    ros_graph.spin_until(lambda: 'no /cmd_vel for 0.5 s: clock runs on at 1x real time' in sim.log_tail(50), 10.0,
                         'the fallback to be logged')
    echo.responsive = True
    resumed_commands = len(echo.sent)
    ros_graph.spin_until(lambda: len(echo.sent) > resumed_commands + 20, 30.0, 'lockstep again with commands')
    assert sim.log_tail(200).count('no /cmd_vel for 0.5 s') == 1


def describe(graph, *names):
    response = graph.call(DescribeParameters, '/nao_sim/describe_parameters', DescribeParameters.Request(names=names))
    return {d.name: d for d in response.descriptors}


def test_parameters_have_descriptors_only_the_pace_changes_at_runtime_and_bad_values_are_refused(ros_graph):
    start_sim(ros_graph, 'lockstep:=false')
    runtime = {'real_time_factor', 'lockstep', 'command_lead_s', 'lockstep_wait_s'}
    fixed = {'scenario', 'seed', 'control_rate_hz', 'motion_noise_q', 'command_timeout_s', 'gui', 'model'}
    descriptors = describe(ros_graph, *sorted(runtime | fixed))
    assert all(d.description for d in descriptors.values())
    assert {name for name, d in descriptors.items() if not d.read_only} == runtime
    rtf = descriptors['real_time_factor']
    assert rtf.type == ParameterType.PARAMETER_DOUBLE
    assert (rtf.floating_point_range[0].from_value, rtf.floating_point_range[0].to_value) == (0.0, 100.0)
    assert descriptors['seed'].integer_range[0].from_value == 0

    (refused,) = ros_graph.set_parameters('nao_sim', seed=4)
    assert not refused.successful and 'read-only' in refused.reason
    (refused,) = ros_graph.set_parameters('nao_sim', real_time_factor=-1.0)
    assert not refused.successful
    (refused,) = ros_graph.set_parameters('nao_sim', command_lead_s=0.019)   # under one control period
    assert not refused.successful and 'control period' in refused.reason
    (accepted,) = ros_graph.set_parameters('nao_sim', command_lead_s=0.02)   # exactly one: the smallest allowed
    assert accepted.successful
    assert ros_graph.get_parameters('nao_sim', 'seed', 'real_time_factor', 'command_lead_s') == \
        {'seed': 0, 'real_time_factor': 1.0, 'command_lead_s': 0.02}

    clocks = []
    ros_graph.node.create_subscription(Clock, '/clock', lambda msg: clocks.append((seconds(msg.clock),
                                                                                  time.monotonic())), 10)
    ros_graph.spin_until(lambda: len(clocks) >= 20, 30.0, '/clock at 1x')
    (accepted,) = ros_graph.set_parameters('nao_sim', real_time_factor=0.0)  # lockstep off: as fast as possible
    assert accepted.successful
    changed_at = time.monotonic()
    ros_graph.spin_until(lambda: clocks[-1][1] > changed_at and len(clocks) > 20, 10.0, 'a /clock after the change')
    first = next(c for c in clocks if c[1] > changed_at)
    ros_graph.spin_until(lambda: clocks[-1][0] > first[0] + 4.0, 30.0, '4 s of sim time')
    assert clocks[-1][0] - first[0] > clocks[-1][1] - first[1], 'real_time_factor 0 did not take effect'
