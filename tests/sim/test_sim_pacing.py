"""pacing.py with fake clocks: the real-time pacer (and its re-base after a stall) and the /cmd_vel lockstep rule."""
import math
import queue
import threading
import time

import pytest

from nao_foql_sim.pacing import (
    CommandLockstep, LockstepConfig, Permit, RealTimePacer, fallback_real_time_factor, step_allowed)

DT = 0.02   # the simulator's default control period


class FakeWall:
    """A wall clock that moves only when the pacer sleeps or the test says so."""

    def __init__(self, now=100.0):
        self.now = now
        self.slept = []

    def clock(self):
        return self.now

    def sleep(self, seconds):
        self.slept.append(seconds)
        self.now += seconds


def test_pacer_holds_sim_time_to_the_real_time_factor():
    wall = FakeWall()
    pacer = RealTimePacer(2.0, clock=wall.clock, sleep=wall.sleep)
    pacer.wait(0.0)
    wall.now += 0.1
    pacer.wait(1.0)
    assert wall.slept == [pytest.approx(0.4)]
    wall.now += 0.08                                  # 0.03 s of wall time behind: 0.06 s of sim time
    pacer.wait(1.1)
    assert len(wall.slept) == 1, 'a simulation behind its schedule does not sleep'
    pacer.wait(1.2)
    assert wall.slept[1:] == [pytest.approx(0.02)], 'within max_lag_s the schedule is kept (the lag is made up)'
    unpaced = RealTimePacer(None, clock=wall.clock, sleep=wall.sleep)
    unpaced.wait(0.0)
    unpaced.wait(50.0)
    assert len(wall.slept) == 2


@pytest.mark.parametrize('factor', [0.0, -1.0, math.nan, math.inf, True])
def test_pacer_refuses_a_factor_that_is_not_positive_and_finite(factor):
    with pytest.raises(ValueError, match='real_time_factor'):
        RealTimePacer(factor)
    with pytest.raises(ValueError, match='real_time_factor'):
        RealTimePacer(1.0).set_real_time_factor(factor)


def test_after_a_stall_the_pacer_re_bases_instead_of_racing_to_catch_up():
    wall = FakeWall()
    pacer = RealTimePacer(1.0, max_lag_s=5 * DT, clock=wall.clock, sleep=wall.sleep)
    steps = 0
    pacer.wait(0.0)
    for _ in range(50):
        steps += 1
        pacer.wait(steps * DT)
    stalled_at = wall.now
    wall.now += 3.0                                   # SIGSTOP, or a machine that froze for 3 s
    steps += 1
    assert pacer.wait(steps * DT) == pytest.approx(3.0 - DT)
    resumed_at = wall.now
    for _ in range(50):                               # 1 s of sim time after the stall ...
        steps += 1
        assert pacer.wait(steps * DT) == 0.0
    assert wall.now - resumed_at == pytest.approx(50 * DT)   # ... takes 1 s of wall time, not 0
    assert resumed_at == stalled_at + 3.0


def test_the_re_base_threshold_is_in_sim_time_and_exclusive():
    # Factor 2: 0.125 s of wall lag is 0.25 s of sim lag, exactly max_lag_s: caught up, not re-based.
    wall = FakeWall(0.0)
    pacer = RealTimePacer(2.0, max_lag_s=0.25, clock=wall.clock, sleep=wall.sleep)
    pacer.wait(0.0)
    wall.now = 0.375
    assert pacer.wait(0.5) == 0.0
    assert pacer.wait(0.75) == 0.0 and wall.slept == [], 'still on the first schedule: no sleep to make up'
    # 0.2 s of wall lag is 0.4 s of sim lag (> 0.25): re-based, although 0.2 < max_lag_s in wall seconds.
    wall = FakeWall(0.0)
    pacer = RealTimePacer(2.0, max_lag_s=0.25, clock=wall.clock, sleep=wall.sleep)
    pacer.wait(0.0)
    wall.now = 0.45
    assert pacer.wait(0.5) == pytest.approx(0.4)
    pacer.wait(0.75)
    assert wall.slept == [pytest.approx(0.125)], 'the new schedule starts at the re-based step'


def test_a_new_factor_starts_a_new_schedule():
    wall = FakeWall()
    pacer = RealTimePacer(1.0, clock=wall.clock, sleep=wall.sleep)
    pacer.wait(0.0)
    pacer.set_real_time_factor(None)
    for steps in range(1, 101):                       # 2 s of sim time as fast as possible
        pacer.wait(steps * DT)
    assert wall.slept == []
    pacer.set_real_time_factor(1.0)
    pacer.wait(101 * DT)
    pacer.wait(102 * DT)
    assert wall.slept == [pytest.approx(DT)], 'back at 1x from here, not 2 s of sleep for the time run unpaced'


def test_without_commands_the_pace_is_real_time_or_slower():
    assert fallback_real_time_factor(None) == 1.0
    assert fallback_real_time_factor(4.0) == 1.0
    assert fallback_real_time_factor(0.5) == 0.5


def test_the_lockstep_rule_at_its_exact_threshold():
    command_at = 5 * DT                               # sim times are whole steps, as Simulation counts them
    assert step_allowed(10 * DT, command_at, 0.1)     # exactly command_lead_s beyond: allowed
    assert not step_allowed(11 * DT, command_at, 0.1)
    assert step_allowed(3 * 0.1, 2 * 0.1, 0.1)        # 0.30000000000000004 vs 0.2 + 0.1: rounding is no step
    assert not step_allowed(command_at + 0.1 + 1e-6, command_at, 0.1)


def test_lockstep_config_refuses_bad_values_by_name():
    for lead in (0.0, -0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match='command_lead_s'):
            LockstepConfig(command_lead_s=lead)
    with pytest.raises(ValueError, match='lockstep_wait_s'):
        LockstepConfig(lockstep_wait_s=0.0)
    with pytest.raises(ValueError, match='lockstep must be true or false'):
        LockstepConfig(lockstep=1)


class CountingClock:
    """A wall clock that stands still (or runs for real) and counts how often it is read."""

    def __init__(self, now=None):
        self.now = now
        self.reads = 0

    def __call__(self):
        self.reads += 1
        return time.monotonic() if self.now is None else self.now


def admit_in_thread(lockstep, next_sim_time):
    result = {}
    thread = threading.Thread(target=lambda: result.setdefault('admission', lockstep.admit(next_sim_time)),
                              daemon=True)   # a failing test must not leave pytest waiting for it
    thread.start()
    return thread, result


def admit_now(lockstep, next_sim_time):
    """admit() that must return at once: a wrong rule fails the test instead of hanging it on the fake clock."""
    thread, result = admit_in_thread(lockstep, next_sim_time)
    thread.join(timeout=5.0)
    assert not thread.is_alive(), f'admit({next_sim_time}) blocked'
    return result['admission']


def test_before_the_first_command_steps_are_not_held():
    lockstep = CommandLockstep(LockstepConfig(), clock=CountingClock(0.0))
    assert admit_now(lockstep, DT) == (Permit.NO_COMMANDS, False)
    assert admit_now(lockstep, 1000.0) == (Permit.NO_COMMANDS, False)


def test_within_the_lead_steps_go_ahead_and_beyond_it_they_wait_for_the_next_command():
    lockstep = CommandLockstep(LockstepConfig(command_lead_s=0.1, lockstep_wait_s=30.0), clock=CountingClock(0.0))
    lockstep.command_received(5 * DT)
    assert admit_now(lockstep, 10 * DT) == (Permit.COMMANDED, False)
    thread, result = admit_in_thread(lockstep, 11 * DT)
    thread.join(timeout=0.2)
    assert thread.is_alive(), 'the step beyond the lead must wait'
    lockstep.command_received(10 * DT)
    thread.join(timeout=10.0)
    assert result['admission'] == (Permit.COMMANDED, True)


def test_no_command_for_lockstep_wait_s_of_wall_time_releases_the_clock():
    clock = CountingClock(50.0)
    lockstep = CommandLockstep(LockstepConfig(lockstep_wait_s=1.0), clock=clock)
    lockstep.command_received(0.0)
    clock.now = 51.0                                  # exactly lockstep_wait_s of silence: released
    assert admit_now(lockstep, 1.0) == (Permit.NO_COMMANDS, False)
    lockstep.command_received(1.0)                    # a command brings the lockstep back
    assert admit_now(lockstep, 1.0 + DT) == (Permit.COMMANDED, False)
    clock.now = 51.0 + 1.0 - 1e-6                     # just short of it: still held
    thread, result = admit_in_thread(lockstep, 2.0)
    thread.join(timeout=0.2)
    assert thread.is_alive()
    clock.now = 52.0
    lockstep.configure(LockstepConfig(lockstep_wait_s=1.0))   # wakes the waiter to look at the clock again
    thread.join(timeout=10.0)
    assert result['admission'] == (Permit.NO_COMMANDS, True)


def test_the_wait_for_a_command_is_a_timed_wait_not_a_busy_loop():
    clock = CountingClock()
    lockstep = CommandLockstep(LockstepConfig(command_lead_s=0.1, lockstep_wait_s=0.2), clock=clock)
    lockstep.command_received(0.0)
    started = time.monotonic()
    assert admit_now(lockstep, 1.0) == (Permit.NO_COMMANDS, True)
    assert time.monotonic() - started >= 0.2 - 1e-3
    assert clock.reads <= 4, f'{clock.reads} clock reads while waiting: a busy loop'


def test_stop_and_lockstep_off_release_a_waiting_step():
    lockstep = CommandLockstep(LockstepConfig(lockstep_wait_s=30.0), clock=CountingClock(0.0))
    lockstep.command_received(0.0)
    thread, result = admit_in_thread(lockstep, 1.0)
    thread.join(timeout=0.2)
    assert thread.is_alive()
    lockstep.configure(LockstepConfig(lockstep=False, lockstep_wait_s=30.0))
    thread.join(timeout=10.0)
    assert result['admission'] == (Permit.FREE_RUNNING, True)
    lockstep.configure(LockstepConfig(lockstep_wait_s=30.0))
    thread, result = admit_in_thread(lockstep, 1.0)
    thread.join(timeout=0.2)
    assert thread.is_alive()
    lockstep.stop()
    thread.join(timeout=10.0)
    assert result['admission'] == (Permit.STOPPED, True)
    assert admit_now(lockstep, 0.0).permit is Permit.STOPPED


def test_a_graph_in_lockstep_never_runs_the_clock_past_the_lead():
    """A simulator loop and a controller thread that commands at every 0.1 s tick of the /clock it sees."""
    lockstep = CommandLockstep(LockstepConfig(command_lead_s=0.1, lockstep_wait_s=5.0))   # wall clock: fails, not hangs
    clock_topic = queue.Queue()
    commands = []
    first_command = threading.Event()

    def controller():
        next_tick = 0.0
        for sim_time in iter(clock_topic.get, None):
            if sim_time >= next_tick - 1e-9:
                commands.append(sim_time)
                lockstep.command_received(sim_time)
                first_command.set()
                next_tick = math.floor(sim_time / 0.1 + 1e-9) * 0.1 + 0.1

    worker = threading.Thread(target=controller, daemon=True)
    worker.start()
    try:
        clock_topic.put(DT)
        assert first_command.wait(timeout=10.0)
        for step in range(2, 201):
            assert lockstep.admit(step * DT).permit is Permit.COMMANDED
            assert step * DT - commands[-1] <= 0.1 + 1e-9, f'/clock {step * DT:.2f} after command {commands[-1]:.2f}'
            clock_topic.put(step * DT)
    finally:
        clock_topic.put(None)
        worker.join(timeout=10.0)
    assert len(commands) == 41   # the first /clock, then every tick 0.1 ... 4.0
