"""The safety stop over time: the last command against every recent scan, with timeouts.

The stop zone (stop_zone.py) decides one command against one scan. Here the
node's inputs arrive one by one, late, twice or from more than one publisher,
and the decision has to stay safe:

- Every scan received within scan_timeout_s counts, and any one of them that
  stops the command stops it: a second publisher on /scan (one that sends all
  +inf, say) can never release a stop the laser asks for.
- A scan's age runs from the older of its stamp and its arrival; one older
  than scan_timeout_s when it arrives, or stamped more than that ahead of the
  clock, is dropped.
- A scan whose stamp is not newer than the newest so far (a duplicate, out of
  order, or a second publisher) is kept for stopping but does not make the
  scans fresh. It is not dropped: rclpy does not say which publisher sent a
  message, so dropping it could drop the laser's scans behind a bogus
  publisher's and leave only the bogus ones.
- A scan that cannot be read (the node drops it) never makes the scans fresh
  either, so a laser that sends only such scans goes stale.
- No fresh scan within scan_timeout_s stops every command (scan stale), as
  Nav2's Collision Monitor does past its source_timeout; no command within
  command_timeout_s or a non-finite one is a stop too.

Times are seconds of the node's clock (sim time under use_sim_time).
"""
from dataclasses import dataclass, field
from math import inf, isfinite

from nao_safety.stop_zone import (BAD_COMMAND, NO_COMMAND, SCAN_STALE, Decision, ScanInBase, StopZoneConfig, combine,
                                  command_is_finite, decide)


@dataclass(frozen=True)
class SafetyStopConfig:
    zone: StopZoneConfig = field(default_factory=StopZoneConfig)
    scan_timeout_s: float = 0.35     # no fresh scan for this long: stopped (three missed 10 Hz scans) [s]
    command_timeout_s: float = 0.5   # no command for this long: one zero command [s]

    def __post_init__(self):
        for name in ('scan_timeout_s', 'command_timeout_s'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not isfinite(value) or value <= 0.0:
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')


@dataclass(frozen=True)
class _Scan:
    since: float              # the older of stamp and arrival: the scan's data is at least this old
    beams: ScanInBase
    fresh: bool               # its stamp was newer than every earlier scan's


class SafetyStop:
    """Holds the last command and the recent scans; decides whether the command may reach the robot."""

    def __init__(self, config: SafetyStopConfig = SafetyStopConfig()):
        self.config = config
        self._forget()

    def _forget(self):
        self._scans = []
        self._newest_stamp = -inf
        self._command = None
        self._command_time = -inf
        self._latest_time = -inf

    def check_clock(self, now: float) -> float:
        """How far the clock went back since the last call (0 if it did not); a jump back (a simulator reset,
        a restarted bag) forgets every scan and the command, whose times would otherwise lie in the future."""
        jump = self._latest_time - now
        if jump > 0.0:
            self._forget()
        self._latest_time = now
        return max(jump, 0.0)

    def add_scan(self, now: float, stamp: float, beams: ScanInBase) -> str | None:
        """Take a scan; return why it is dropped or not fresh (for a log line), None if it is taken as fresh."""
        timeout = self.config.scan_timeout_s
        if now - stamp > timeout:
            return f'scan stamped {now - stamp:.3f} s ago (more than scan_timeout_s {timeout} s): dropped'
        if stamp - now > timeout:
            return (f'scan stamped {stamp - now:.3f} s ahead of the clock (more than scan_timeout_s {timeout} s; '
                    f'do the laser and this node use the same clock, /clock under use_sim_time?): dropped')
        fresh = stamp > self._newest_stamp
        self._scans.append(_Scan(since=min(stamp, now), beams=beams, fresh=fresh))
        if fresh:
            self._newest_stamp = stamp
            return None
        return (f'scan stamp {stamp:.3f} s is not newer than the newest so far ({self._newest_stamp:.3f} s): '
                f'duplicate, out of order or a second publisher; it may stop the robot but is not a fresh scan')

    def set_command(self, now: float, command) -> Decision:
        """Take a command (vx, vy, vz, wx, wy, wz) and decide it."""
        self._command = tuple(float(value) for value in command)
        self._command_time = now
        return self.decide(now)

    @property
    def command(self):
        return self._command

    def decide(self, now: float) -> Decision:
        """The decision for the last command now."""
        timeout = self.config.scan_timeout_s
        self._scans = [scan for scan in self._scans if now - scan.since <= timeout]
        if self._command is None or now - self._command_time > self.config.command_timeout_s:
            return Decision(stopped=True, reason=NO_COMMAND)
        if not command_is_finite(self._command):
            return Decision(stopped=True, reason=BAD_COMMAND)
        if not any(scan.fresh for scan in self._scans):
            return Decision(stopped=True, reason=SCAN_STALE)
        vx, vy = self._command[0], self._command[1]
        return combine([decide(vx, vy, scan.beams, self.config.zone) for scan in self._scans])
