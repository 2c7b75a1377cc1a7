"""safety_stop in a real rclpy graph, on sim time that the test publishes on /clock.

The test owns the clock, so nothing goes stale while it waits for discovery or
messages, and every timeout is crossed exactly when the test advances time.
It synchronises on messages only: a command's output is the next /cmd_vel, and
a zero that arrives after a scan with no command sent can only be that scan's.
"""
import math
import pathlib
import signal
import subprocess
import sys

import pytest
from geometry_msgs.msg import Twist
from nao_foql_msgs.msg import SafetyStatus
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan

MODULE = 'nao_safety.safety_stop_node'
PARAMS_FILE = pathlib.Path(__file__).resolve().parents[2] / 'ros2_ws/src/nao_safety/config/safety_stop.yaml'
BEAMS = 667
ANGLE_INCREMENT = math.radians(240.0) / (BEAMS - 1)
SCAN_PERIOD = 0.1
WALK = (0.16, 0.0, 0.0)
BACK = (-0.08, 0.0, 0.0)
TIMEOUT = 20.0


def ranges_with_wall_ahead(distance, half_width=0.1):
    """+inf everywhere but a wall across the course `distance` m ahead of the laser."""
    ranges = []
    for i in range(BEAMS):
        bearing = -math.radians(120.0) + ANGLE_INCREMENT * i
        hit = math.cos(bearing) > 0 and abs(distance * math.tan(bearing)) <= half_width
        ranges.append(distance / math.cos(bearing) if hit else math.inf)
    return ranges


CLEAR = [math.inf] * BEAMS


def twist(vx, vy, wz):
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = float(vx), float(vy), float(wz)
    return msg


def velocity(msg):
    return (msg.linear.x, msg.linear.y, msg.angular.z)


class Rig:
    """The safety stop node with a clock, a laser and a controller played by the test."""

    def __init__(self, graph, *params):
        args = ['--ros-args', '--params-file', str(PARAMS_FILE), '-p', 'use_sim_time:=true']
        for param in params:
            args += ['-p', param]
        self.graph = graph
        self.process = graph.start_module('safety_stop', MODULE, *args)
        node = graph.node
        self.clock = node.create_publisher(Clock, '/clock', 10)
        self.laser = node.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
        self.controller = node.create_publisher(Twist, '/cmd_vel_nav', 10)
        self.outputs = []
        self.states = []
        output_sub = node.create_subscription(Twist, '/cmd_vel', self.outputs.append, 10)
        state_sub = node.create_subscription(SafetyStatus, '/safety_stop/state', self.states.append, 10)
        self.time = 99.0
        for publisher in (self.clock, self.laser, self.controller):
            graph.spin_until(lambda p=publisher: p.get_subscription_count() > 0, TIMEOUT,
                             f'safety_stop subscribing {publisher.topic_name}')
        for subscription in (output_sub, state_sub):
            graph.spin_until(lambda s=subscription: s.get_publisher_count() > 0, TIMEOUT,
                             f'safety_stop publishing {subscription.topic_name}')
        self.sync_clock()

    def sync_clock(self):
        """Advance the clock a second at a time until the node's once-a-second state shows the test's time.

        Discovery is not symmetric: the node's /clock reader or its state writer may match a moment after
        the test saw them, and the message in between is lost; each attempt fires the state timer anew.
        """
        for _ in range(40):
            self.tick(1.0)
            try:
                self.graph.spin_until(lambda: self.states and self.states[-1].header.stamp.sec == int(self.time),
                                      0.5, 'the state stamped with the test clock')
                return
            except TimeoutError:
                continue
        raise TimeoutError(f'safety_stop never reported sim time {self.time}\n{self.graph.describe_processes()}')

    def tick(self, dt=SCAN_PERIOD):
        self.time += dt
        msg = Clock()
        msg.clock.sec = int(self.time)
        msg.clock.nanosec = int(round((self.time - int(self.time)) * 1e9))
        self.clock.publish(msg)

    def scan(self, ranges, publisher=None, frame='laser', stamp_offset=0.0):
        msg = LaserScan()
        stamp = self.time + stamp_offset
        msg.header.stamp.sec = int(stamp)
        msg.header.stamp.nanosec = int(round((stamp - int(stamp)) * 1e9))
        msg.header.frame_id = frame
        msg.angle_min, msg.angle_max = -math.radians(120.0), math.radians(120.0)
        msg.angle_increment = ANGLE_INCREMENT
        msg.scan_time = SCAN_PERIOD
        msg.range_min, msg.range_max = 0.02, 5.6
        msg.ranges = [float(r) for r in ranges]
        (publisher or self.laser).publish(msg)

    def next_output(self, what):
        count = len(self.outputs)
        self.graph.spin_until(lambda: len(self.outputs) > count, TIMEOUT, what)
        return velocity(self.outputs[count])

    def command(self, vx, vy=0.0, wz=0.0, timeout=TIMEOUT):
        """Send one command; return what reached /cmd_vel for it."""
        count = len(self.outputs)
        self.controller.publish(twist(vx, vy, wz))
        self.graph.spin_until(lambda: len(self.outputs) > count, timeout, f'the output for ({vx}, {vy}, {wz})')
        return velocity(self.outputs[-1])

    def walk_until_passed(self, ranges, command=WALK, steps=30):
        """Step (clock, scan, command) until the command reaches /cmd_vel unchanged; return the steps it took.

        A step whose output does not come (the node's /cmd_vel writer matching the test a moment late, at the
        start) is taken again.
        """
        for step in range(1, steps + 1):
            self.tick()
            self.scan(ranges)
            try:
                if self.command(*command, timeout=2.0) == command:
                    return step
            except TimeoutError:
                continue
        raise AssertionError(f'{command} never passed in {steps} steps; states: {self.states[-3:]}')

    def wait_for_state(self, reason):
        self.graph.spin_until(lambda: self.states and self.states[-1].reason == reason, TIMEOUT,
                              f'state "{reason}" (last: {self.states[-1:]})')
        return self.states[-1]

    def wait_for_log(self, text, after=None):
        """Wait for a log line containing text (later in the log than the first line containing after)."""
        def logged():
            log = pathlib.Path(self.process.log_path).read_text(errors='replace')
            return text in log and (after is None or log.rfind(text) > log.find(after) >= 0)
        self.graph.spin_until(logged, TIMEOUT, f'log line "{text}"' + (f' after "{after}"' if after else ''))

    def parameter(self, name):
        request = GetParameters.Request(names=[name])
        value = self.graph.call(GetParameters, '/safety_stop/get_parameters', request).values[0]
        return value.double_value if value.type == ParameterType.PARAMETER_DOUBLE else value.integer_value

    def set_double(self, name, value):
        request = SetParameters.Request(parameters=[Parameter(
            name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
        return self.graph.call(SetParameters, '/safety_stop/set_parameters', request).results[0]


@pytest.fixture
def rig(ros_graph):
    return Rig(ros_graph)


def test_walking_passes_unchanged_with_a_clear_scan(rig):
    rig.walk_until_passed(CLEAR)
    rig.tick()
    rig.scan(CLEAR)
    assert rig.command(0.12, -0.03, 0.4) == (0.12, -0.03, 0.4)
    assert rig.command(0.0, 0.0, 0.0) == (0.0, 0.0, 0.0)   # zero commands are republished too (lockstep)
    state = rig.wait_for_state('clear')
    assert not state.stopped
    assert state.header.frame_id == 'base_link'
    assert 99.0 < state.header.stamp.sec <= int(rig.time) + 1   # sim time, not wall time


def test_a_return_cluster_entering_the_zone_stops_at_the_first_scan_that_shows_it(rig):
    rig.walk_until_passed(ranges_with_wall_ahead(0.5))    # seen, but beyond the reach (0.268 m at 0.16 m/s)
    rig.tick()
    rig.scan(ranges_with_wall_ahead(0.25))               # no command after it: only this scan can stop the robot
    assert rig.next_output('the zero the occupied scan brings') == (0.0, 0.0, 0.0)
    state = rig.wait_for_state('obstacle')
    assert state.stopped and state.points_in_zone >= 3
    assert state.closest_m == pytest.approx(0.25, abs=1e-3)
    assert state.zone_length_m == pytest.approx(0.22 + 0.16 * 0.3, abs=1e-6)
    rig.wait_for_log('returns within 0.268 m along the motion (closest 0.250 m): zero velocity')
    assert rig.command(*WALK) == (0.0, 0.0, 0.0)
    assert rig.command(*BACK) == BACK                       # moving away passes while walking on is stopped
    assert rig.command(0.0, 0.0, 0.5) == (0.0, 0.0, 0.5)    # turning in place approaches nothing

    steps = rig.walk_until_passed(CLEAR)                    # the obstacle goes away
    # The occupied scan counts until it is older than scan_timeout_s (0.35 s): released 0.4 s later, give or take
    # the one tick by which the node's /clock may trail the scan or the command.
    assert 3 <= steps <= 5
    assert rig.wait_for_state('clear').stopped is False
    rig.wait_for_log('safety stop released: stop zone clear', after='(closest 0.250 m): zero velocity')


def test_stale_scan_stops_the_robot(rig):
    rig.walk_until_passed(CLEAR)
    for _ in range(2):                  # 0.1, 0.2 s without a scan (0.3 s if /clock trailed it): still fresh
        rig.tick()
        assert rig.command(*WALK) == WALK
    for _ in range(2):                  # 0.4 s > scan_timeout_s 0.35 s
        rig.tick()
        rig.controller.publish(twist(*WALK))
    rig.graph.spin_until(lambda: velocity(rig.outputs[-1]) == (0.0, 0.0, 0.0), TIMEOUT, 'a zero once stale')
    assert rig.wait_for_state('scan stale').stopped
    rig.wait_for_log('(scan stale): zero velocity')


def test_stale_scan_stops_the_robot_without_a_new_command(rig):
    rig.walk_until_passed(CLEAR)
    rig.tick(0.4)
    assert rig.next_output('the zero the timer sends') == (0.0, 0.0, 0.0)
    assert rig.wait_for_state('scan stale').stopped


def test_a_second_publisher_sending_all_inf_does_not_release_a_stop(rig, ros_graph):
    """Here the laser, the bogus publisher and the controller run at real time (10 Hz wall). Stepped as fast as
    the test can, sim time ran about 10x real time, and the laser's scans, delivered a few steps behind the bogus
    ones under load, were already older than scan_timeout_s of sim time when they came."""
    bogus = ros_graph.node.create_publisher(LaserScan, '/scan', qos_profile_sensor_data)
    ros_graph.spin_until(lambda: bogus.get_subscription_count() > 0, TIMEOUT, 'the bogus publisher matched')
    wall = ranges_with_wall_ahead(0.2)
    rig.walk_until_passed(CLEAR)
    rig.tick()
    rig.scan(wall)
    assert rig.next_output('the stop') == (0.0, 0.0, 0.0)
    first = len(rig.outputs)
    steps = [0]

    def step():
        rig.tick()
        rig.scan(wall)
        # the bogus one sends newer stamps, first just after the laser's, then ahead of the clock
        rig.scan(CLEAR, publisher=bogus, stamp_offset=0.01 if steps[0] < 10 else 0.2)
        rig.controller.publish(twist(*WALK))
        steps[0] += 1

    timer = ros_graph.node.create_timer(SCAN_PERIOD, step)
    # 2 s: every scan of the laser's ages out of the 0.35 s window many times over
    ros_graph.spin_until(lambda: steps[0] >= 20 and len(rig.outputs) >= first + 20, TIMEOUT, '20 steps at 10 Hz')
    ros_graph.node.destroy_timer(timer)
    passed = [velocity(o) for o in rig.outputs[first:] if velocity(o) != (0.0, 0.0, 0.0)]
    assert not passed, f'released: {passed}\n{rig.process.log_tail(40)}'
    assert rig.states[-1].reason == 'obstacle'
    rig.wait_for_log('2 publishers on /scan')


def test_blind_scan_and_bad_command_stop(rig):
    rig.walk_until_passed(CLEAR)
    rig.tick()
    rig.scan([math.nan] * BEAMS)
    assert rig.next_output('the zero a blind scan brings') == (0.0, 0.0, 0.0)
    assert rig.wait_for_state('scan blind').stopped
    rig.wait_for_log('(scan blind): zero velocity')
    rig.walk_until_passed(CLEAR)
    assert rig.command(math.nan, 0.0, 0.0) == (0.0, 0.0, 0.0)
    assert rig.wait_for_state('bad command').stopped
    rig.wait_for_log('(bad command): zero velocity')
    assert rig.command(*WALK) == WALK


def test_scans_in_another_frame_are_dropped(rig):
    rig.walk_until_passed(CLEAR)
    rig.tick()
    rig.scan(ranges_with_wall_ahead(0.2), frame='base_laser')
    rig.wait_for_log('scan in frame "base_laser", not "laser": dropped')
    rig.scan(CLEAR)
    assert rig.command(*WALK) == WALK


def test_no_command_gives_one_zero(ros_graph):
    # The test sends ticks and scans in bursts here, with no command to wait for, and the node's /clock may
    # trail them: a long scan timeout keeps every scan fresh, so the command timeout is all that is tested.
    rig = Rig(ros_graph, 'scan_timeout_s:=2.0')
    rig.walk_until_passed(CLEAR)
    for _ in range(6):                  # 0.6 s > command_timeout_s 0.5 s
        rig.tick()
        rig.scan(CLEAR)
    assert rig.next_output('the zero for a silent controller') == (0.0, 0.0, 0.0)
    assert rig.wait_for_state('no command').stopped
    rig.wait_for_log('no command on /cmd_vel_nav for more than 0.5 s: zero velocity')
    outputs = len(rig.outputs)
    for _ in range(5):
        rig.tick()
        rig.scan(CLEAR)
    rig.tick()
    rig.scan(CLEAR)
    assert rig.command(*WALK) == WALK
    assert len(rig.outputs) == outputs + 1   # one zero for the silence, not one per scan


def test_runtime_parameters_are_validated_and_applied(rig):
    rig.walk_until_passed(ranges_with_wall_ahead(0.4))       # 0.4 m: beyond the reach of 0.268 m
    refused = rig.set_double('stop_distance_m', -1.0)
    assert not refused.successful and 'stop_distance_m' in refused.reason
    refused = rig.set_double('stop_distance_m', 0.0)          # inside the descriptor's range, refused by validation
    assert not refused.successful and 'stop_distance_m must be > 0' in refused.reason
    assert rig.parameter('stop_distance_m') == 0.22
    rig.tick()
    rig.scan(ranges_with_wall_ahead(0.4))
    assert rig.command(*WALK) == WALK                          # behaviour unchanged

    assert rig.set_double('stop_distance_m', 0.45).successful
    assert rig.parameter('stop_distance_m') == 0.45
    rig.tick()
    rig.scan(ranges_with_wall_ahead(0.4))
    assert rig.command(*WALK) == (0.0, 0.0, 0.0)
    assert rig.wait_for_state('obstacle').zone_length_m == pytest.approx(0.45 + 0.16 * 0.3, abs=1e-6)

    read_only = rig.set_double('laser_x', 0.1)
    assert not read_only.successful and rig.parameter('laser_x') == 0.0


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_exits_zero_without_traceback(ros_graph, sig):
    rig = Rig(ros_graph)
    rig.walk_until_passed(CLEAR)
    count = len(rig.outputs)
    # The signal lands while the node is busy publishing: commands at 500 Hz until it has exited.
    flood = ros_graph.node.create_timer(0.002, lambda: rig.controller.publish(twist(*WALK)))
    rig.graph.spin_until(lambda: len(rig.outputs) > count + 50, TIMEOUT, 'the node busy with the flood')
    rig.process.popen.send_signal(sig)
    code = ros_graph.wait_for_exit(rig.process, 20.0)
    ros_graph.node.destroy_timer(flood)
    log = pathlib.Path(rig.process.log_path).read_text(errors='replace')
    assert code == 0, log
    assert 'Traceback' not in log and 'terminate called' not in log


@pytest.mark.parametrize('param, named', [
    ('stop_distance_m:=-1.0', 'stop_distance_m'),
    ('stop_distance_m:=0.0', 'stop_distance_m'),
    ('min_points:=0', 'min_points'),
    ('scan_timeout_s:=0.0', 'scan_timeout_s'),
    ('input_topic:=/cmd_vel', 'input_topic'),
    ('laser_frame:=""', 'laser_frame'),
])
def test_bad_parameters_refuse_to_start(ros_graph, param, named):
    result = subprocess.run([sys.executable, '-m', MODULE, '--ros-args', '--params-file', str(PARAMS_FILE),
                             '-p', param], capture_output=True, text=True, timeout=60, env=ros_graph.env)
    assert result.returncode == 2, result.stderr
    assert named in result.stderr and 'refusing to start' in result.stderr
    assert 'Traceback' not in result.stderr
