"""stop_signals.py: a stop that hangs says where, before bringup's SIGKILL; a prompt one says nothing."""
import subprocess
import sys
import textwrap

NODE_THAT_STOPS = textwrap.dedent('''
    import os, signal, sys, threading
    from nao_foql_sim.stop_signals import StopSignals

    class Executor:
        def spin_once(self, timeout_sec):
            os.kill(os.getpid(), signal.SIGINT)

    def take_down_the_participant(hang_s):
        threading.Event().wait(hang_s)

    stop = StopSignals(stuck_stop_report_s=0.3)
    stop.spin(Executor())
    print('stopping on', stop.received, flush=True)
    take_down_the_participant(float(sys.argv[1]))
''')


def run_node(hang_s):
    return subprocess.run([sys.executable, '-c', NODE_THAT_STOPS, str(hang_s)], capture_output=True, text=True,
                          timeout=30)


def test_a_stop_that_hangs_past_the_report_time_prints_each_threads_stack():
    result = run_node(1.5)
    assert result.returncode == 0 and 'stopping on SIGINT' in result.stdout
    assert 'most recent call first' in result.stderr and 'take_down_the_participant' in result.stderr, result.stderr


def test_a_stop_within_the_report_time_prints_nothing():
    result = run_node(0.0)
    assert result.returncode == 0 and result.stderr == ''
