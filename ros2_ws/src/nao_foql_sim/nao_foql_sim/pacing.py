"""When the simulator may take its next step: against wall time (RealTimePacer) and against the commands (lockstep).

The simulation itself never reads a wall clock; the node asks these two
before and after each step.

- RealTimePacer keeps sim time from running ahead of real_time_factor x wall
  time. A simulation that has fallen behind its schedule by more than
  max_lag_s of sim time (the process was stopped, the machine was busy) does
  not race to make the time up: the schedule is re-based at the current step.
  Racing ran 3.3 s of sim time in 0.23 s after a 3 s stall, far faster than
  the graph can follow, and the controller saturated for 0.7 s.
- CommandLockstep keeps sim time from running more than command_lead_s
  beyond the sim time at which the last velocity command arrived, so that at
  any real-time factor (0 = as fast as possible included) the robot never
  walks on a command the graph would already have replaced: at factor 0 the
  graph fell behind and the robot passed obstacles at 0.216 m instead of
  0.32 m. The velocity source sends one command per control period of sim
  time (driven by /clock), so command_lead_s must be at least that period or
  the graph stalls. With no command for wait_s of wall time (nothing commands
  the robot: the controller has not started or has died, or the simulator
  runs alone) or before the first command, steps are not held: /clock runs on
  so that nodes started later see time, and the node paces it at no more than
  real time (fallback_real_time_factor).
"""
from dataclasses import dataclass
from enum import Enum
from math import isfinite
import threading
import time
from typing import NamedTuple

TIME_EPSILON_S = 1e-9
"""Sim times are sums of control periods: compare them with this tolerance for rounding."""


def check_real_time_factor(real_time_factor: float | None) -> None:
    if real_time_factor is not None and (isinstance(real_time_factor, bool) or not (
            isinstance(real_time_factor, (int, float)) and isfinite(real_time_factor) and real_time_factor > 0.0)):
        raise ValueError(f'real_time_factor must be None or a finite number > 0, got {real_time_factor!r}')


def fallback_real_time_factor(real_time_factor: float | None) -> float:
    """The pace without commands: real time, or the configured factor if it is slower (None: as fast as possible)."""
    return 1.0 if real_time_factor is None else min(1.0, real_time_factor)


class RealTimePacer:
    """Keeps sim time from running ahead of real_time_factor x wall time (None: as fast as possible).

    After falling more than max_lag_s of sim time behind the schedule, the
    schedule is re-based at the current step instead of being caught up.
    """

    def __init__(self, real_time_factor: float | None, max_lag_s: float = 0.1, clock=time.monotonic,
                 sleep=time.sleep):
        check_real_time_factor(real_time_factor)
        if not (isfinite(max_lag_s) and max_lag_s >= 0.0):
            raise ValueError(f'max_lag_s must be a finite number >= 0, got {max_lag_s!r}')
        self.real_time_factor = real_time_factor
        self.max_lag_s = max_lag_s
        self._clock = clock
        self._sleep = sleep
        self._origin = None   # (wall time, sim time) the schedule counts from

    def set_real_time_factor(self, real_time_factor: float | None) -> None:
        """A new factor holds from the next step on (the schedule restarts there)."""
        check_real_time_factor(real_time_factor)
        if real_time_factor != self.real_time_factor:
            self.real_time_factor = real_time_factor
            self._origin = None

    def wait(self, sim_time: float) -> float:
        """Call after each step with the new sim time: sleeps while the simulation is ahead.

        Returns the sim seconds dropped by a re-base (0.0 when on schedule).
        """
        now = self._clock()
        if self.real_time_factor is None or self._origin is None:
            self._origin = (now, sim_time)
            return 0.0
        wall_origin, sim_origin = self._origin
        ahead_wall = wall_origin + (sim_time - sim_origin) / self.real_time_factor - now
        if ahead_wall > 0.0:
            self._sleep(ahead_wall)
            return 0.0
        behind = -ahead_wall * self.real_time_factor
        if behind > self.max_lag_s:
            self._origin = (now, sim_time)
            return behind
        return 0.0


@dataclass(frozen=True)
class LockstepConfig:
    """The lockstep rule's settings; names are the node's parameters."""

    lockstep: bool = True
    command_lead_s: float = 0.1      # sim s beyond the last command; >= the velocity source's period
    lockstep_wait_s: float = 1.0     # wall s without a command before steps are no longer held

    def __post_init__(self):
        if not isinstance(self.lockstep, bool):
            raise ValueError(f'lockstep must be true or false, got {self.lockstep!r}')
        for name in ('command_lead_s', 'lockstep_wait_s'):
            value = getattr(self, name)
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be a finite number > 0 s, got {value!r}')


class Permit(Enum):
    """Why a step may go ahead."""

    COMMANDED = 'within command_lead_s of the last command'
    NO_COMMANDS = 'no command yet, or none for lockstep_wait_s: not held, paced at <= real time'
    FREE_RUNNING = 'lockstep off'
    STOPPED = 'stop() was called: take no more steps'


class Admission(NamedTuple):
    permit: Permit
    held: bool   # the step waited for a command


def step_allowed(next_sim_time: float, command_sim_time: float, command_lead_s: float) -> bool:
    """The lockstep rule: a step may end at most command_lead_s after the sim time of the last command."""
    return next_sim_time <= command_sim_time + command_lead_s + TIME_EPSILON_S


class CommandLockstep:
    """Holds each step until the lockstep rule allows it (thread-safe: commands arrive on another thread)."""

    def __init__(self, config: LockstepConfig = LockstepConfig(), clock=time.monotonic):
        self._config = config
        self._clock = clock
        self._condition = threading.Condition()
        self._command_sim_time = None
        self._command_wall_time = None
        self._stopped = False

    def configure(self, config: LockstepConfig) -> None:
        with self._condition:
            self._config = config
            self._condition.notify_all()

    def command_received(self, sim_time: float) -> None:
        """A velocity command arrived while the simulation was at sim_time."""
        with self._condition:
            self._command_sim_time = sim_time
            self._command_wall_time = self._clock()
            self._condition.notify_all()

    def stop(self) -> None:
        """Release a waiting admit() for good (shutdown)."""
        with self._condition:
            self._stopped = True
            self._condition.notify_all()

    def admit(self, next_sim_time: float) -> Admission:
        """Block until the step that ends at next_sim_time may be taken, and say why it may."""
        held = False
        with self._condition:
            while not self._stopped:
                config = self._config
                if not config.lockstep:
                    return Admission(Permit.FREE_RUNNING, held)
                if self._command_sim_time is None:
                    return Admission(Permit.NO_COMMANDS, held)
                if step_allowed(next_sim_time, self._command_sim_time, config.command_lead_s):
                    return Admission(Permit.COMMANDED, held)
                silent_s = self._clock() - self._command_wall_time
                if silent_s >= config.lockstep_wait_s:
                    return Admission(Permit.NO_COMMANDS, held)
                held = True
                self._condition.wait(config.lockstep_wait_s - silent_s)
            return Admission(Permit.STOPPED, held)
