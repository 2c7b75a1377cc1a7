"""Fixtures of the fault-injection suite (mission_harness.py has the harness)."""
import signal

import pytest

from mission_harness import Mission, node_processes


@pytest.fixture
def mission(ros_graph, tmp_path):
    """Start a mission: mission(*bringup_flags) -> Mission."""
    started = []

    def start(*flags, **options):
        started.append(Mission(ros_graph, tmp_path / f'run{len(started)}', *flags, **options))
        return started[-1]

    yield start
    for run in started:
        if run.process.running():
            run.process.popen.send_signal(signal.SIGINT)
            ros_graph.wait_for_exit(run.process, 60.0)
        assert node_processes(run.run_dir) == {}, 'node processes outlived bringup'
