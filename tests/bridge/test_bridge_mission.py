"""The swap the users want: `bringup.py --robot nao` runs the same graph against a NAO (here the fake NAOqi).

Only the robot node changes (nao_bridge instead of nao_sim); FastSLAM, the
monitor, the planner and the controller run unchanged, on wall time.
"""
import json
import math
import sys
from pathlib import Path

import pytest

from nao_foql_sim.scenario import load_scenario

BRINGUP = Path(__file__).resolve().parents[2] / 'scripts' / 'bringup.py'


@pytest.mark.slow
def test_bringup_runs_the_mission_against_the_fake_nao(ros_graph, tmp_path, fake_naoqi_process):
    scenario = load_scenario('paper_two_obstacles')
    bringup = ros_graph.start('bringup', [
        sys.executable, str(BRINGUP), '--robot', 'nao', '--nao-ip', '127.0.0.1',
        '--nao-port', str(fake_naoqi_process.port), '--quiet', '--domain-id', str(ros_graph.domain_id),
        '--run-dir', str(tmp_path / 'run'), '--until-goal', '--timeout', '150'])
    bringup.may_exit = True
    assert ros_graph.wait_for_exit(bringup, 180.0) == 0, bringup.log_tail(40)
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    assert summary['reached_goal'] and summary['foql_path_published']
    assert summary['plans'] and summary['plans'][0]['success']
    assert summary['collisions'] is None  # no simulator: nothing counts contacts, and the summary says so
    x, y, _yaw = fake_naoqi_process.control().truePose()
    assert math.hypot(x - scenario.goal[0], y - scenario.goal[1]) < 0.15
    moves = fake_naoqi_process.calls('ALMotion.move')
    assert moves and max(call[2] for call in moves) > 0.05
    assert fake_naoqi_process.calls('ALMotion.stopMove')
