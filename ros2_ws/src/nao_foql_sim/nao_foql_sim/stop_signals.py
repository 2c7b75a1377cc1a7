"""How this package's nodes stop: SIGINT and SIGTERM only ask; the node then takes itself down in order.

rclpy's own signal handlers shut the context down inside the signal, under
threads that still publish on it or wait in it. nao_sim's simulation loop then
raised "publisher's context is invalid", and its executor thread (a daemon,
never joined) was still inside rcl_wait when the interpreter finalised: Python
ends such a thread with pthread_exit when it asks for the GIL back, the forced
unwind crosses rclpy's C++ frames and aborts the process ("terminate called
without an active exception", SIGABRT) before the DDS participant is
destroyed, and a participant that is never destroyed leaves its Fast DDS
shared-memory segments (/dev/shm/fastrtps_*, sem.fastrtps_*) behind.

So the nodes start rclpy without its signal handlers. A signal is only
recorded here (the handler takes no lock, so it cannot deadlock with
whatever the main thread holds); the main thread spins in slices of
SPIN_PERIOD_S, notices it, stops and joins its own threads, destroys the
node while nothing else uses it (rmw_fastrtps destroys a context's
participant with its last node, and the participant removes its segments;
rclpy.shutdown alone does not), shuts rclpy down and returns 0.

A stop that takes longer than STUCK_STOP_REPORT_S prints every thread's
Python stack to stderr (faulthandler), before bringup's SIGKILL at 8 s: once
in CI nao_sim did not exit within 8 s of SIGINT and left no line to say where
it was.
"""
import faulthandler
import signal

SPIN_PERIOD_S = 0.1
"""The longest a stop signal waits to be noticed."""

STUCK_STOP_REPORT_S = 5.0
"""After a stop signal, how long the node may take down its threads and its participant before it prints where
each thread is (bringup kills a node 8 s after SIGINT)."""


class StopSignals:
    """Records the first SIGINT or SIGTERM; install before rclpy.init(signal_handler_options=NO)."""

    def __init__(self, stuck_stop_report_s: float = STUCK_STOP_REPORT_S):
        self.received = None
        self._stuck_stop_report_s = stuck_stop_report_s
        for number in (signal.SIGINT, signal.SIGTERM):
            signal.signal(number, self._record)

    def _record(self, number, _frame):
        self.received = signal.Signals(number).name

    def spin(self, executor, keep_going=lambda: True) -> None:
        """Spin executor until a stop signal arrives or keep_going() is false; callback errors propagate."""
        while self.received is None and keep_going():
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
        if self.received is not None:
            faulthandler.dump_traceback_later(self._stuck_stop_report_s)
