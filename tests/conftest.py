"""Shared fixtures. ROS graph tests use `ros_graph` (see tests/rosgraph.py)."""
import os
import sys
import tempfile
from pathlib import Path

import pytest

TESTS_DIR = Path(__file__).resolve().parent
REPO_ROOT = TESTS_DIR.parent
sys.path[:0] = [str(TESTS_DIR), str(REPO_ROOT / 'scripts')]

# rclpy sets up logging once per process, on the first init: keep it out of ~/.ros.
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='nao_foql_test_log_'))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


@pytest.fixture
def ros_graph(tmp_path):
    """An isolated ROS graph (own domain id, localhost discovery, own log dir) for one test."""
    from rosgraph import RosGraph
    graph = RosGraph(tmp_path)
    try:
        yield graph
    finally:
        graph.close()
