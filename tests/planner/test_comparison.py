"""Statistics of the learner comparison, compare_learners.py end to end, and the figures."""
import json

import numpy as np
import pytest

from nao_foql_planner.comparison import summarise
from nao_foql_planner.fis import PAPER_FIS
from nao_foql_planner.learner import GreedyPath, SeedRuns
from nao_foql_planner.plots import (plot_fis_surface, plot_memberships, plot_path_steps, plot_paths,
                                    plot_tentative_steps)


def runs_of(path_steps, steps_per_episode):
    path_steps = np.array(path_steps)
    return SeedRuns(algorithm='foql', seeds=tuple(range(len(path_steps))), path_steps=path_steps,
                    steps_per_episode=np.array(steps_per_episode), paths_at={})


def test_summary_statistics():
    runs = runs_of([[-1, 5, 5, 5], [-1, -1, 5, 5], [-1, -1, -1, 7], [5, 5, 5, 5]],
                   [[10, 20, 30, 40]] * 4)
    block = summarise(runs, optimal_steps=5, checkpoints=(2, 4))
    assert block['episodes_to_optimal'] == [2, 3, None, 1]
    assert block['median'] == 2 and block['iqr'] == [1, 3]
    assert block['reach_fraction'] == {'2': 0.5, '4': 1.0}
    assert block['optimal_fraction'] == {'2': 0.5, '4': 0.75}
    assert block['path_steps_mean'] == {'2': 5.0, '4': pytest.approx(5.5)}
    assert block['tentative_steps_mean'] == {'2': 15.0, '4': 25.0}


def test_median_is_none_when_more_than_half_never():
    runs = runs_of([[-1, -1], [-1, -1], [5, 5]], [[1, 1]] * 3)
    block = summarise(runs, optimal_steps=5, checkpoints=(1,))
    assert block['median'] is None and block['iqr'] == [1, None]
    assert block['path_steps_mean'] == {'1': 5.0}
    half = summarise(runs_of([[-1], [5]], [[1], [1]]), optimal_steps=5, checkpoints=(1,))
    assert half['median'] == 1
    with pytest.raises(ValueError, match='checkpoints'):
        summarise(runs, optimal_steps=5, checkpoints=(3,))


def test_compare_learners_end_to_end(compare_learners, tmp_path, capsys):
    out = tmp_path / 'result.json'
    figures = tmp_path / 'figures'
    code = compare_learners.main(['--seeds', '3', '--episodes', '30', '--checkpoints', '10,30',
                                  '--json', str(out), '--plot', str(figures)])
    assert code == 0
    result = json.loads(out.read_text())
    assert result['scenario'] == 'paper_two_obstacles' and result['optimal_steps'] == 21
    assert result['seeds'] == 3 and result['episodes'] == 30
    assert set(result['algorithms']) == {'traditional', 'optimized', 'foql', 'foql_plus'}
    assert result['reference']['algorithm'] == 'astar' and result['reference']['path_steps'] == 21
    assert result['algorithms']['foql_plus']['optimal_fraction'] == {'10': 1.0, '30': 1.0}
    foql = result['algorithms']['foql']
    assert len(foql['episodes_to_optimal']) == 3
    assert set(foql['reach_fraction']) == {'10', '30'}
    assert result['board']['size_m'] == [1.2, 1.5]
    names = {path.name for path in figures.iterdir()}
    assert names == {'fig4_memberships.png', 'fig5_fis_surface.png', 'paths_N10.png', 'paths_N30.png',
                     'fig9a_path_steps.png', 'fig9b_tentative_steps.png', 'optimal_by.png'}
    table = capsys.readouterr().out
    assert 'foql' in table and 'reach@30' in table and 'astar' in table.splitlines()[-1]


def test_compare_learners_on_generated_boards(compare_learners, tmp_path, capsys):
    out = tmp_path / 'boards.json'
    code = compare_learners.main(['--boards', 'random:3', '--seeds', '2', '--episodes', '30', '--checkpoints',
                                  '25,30', '--algorithms', 'foql,foql_plus', '--json', str(out), '--plot',
                                  str(tmp_path)])
    result = json.loads(out.read_text())
    assert code == 0 and result['boards'] == 'random:3' and len(result['board_list']) == 3
    plus = result['algorithms']['foql_plus']
    assert len(plus['episodes_to_optimal']) == 6 and plus['optimal_by']['25'] == 1.0
    assert (tmp_path / 'boards_optimal_by.png').exists()
    assert 'optimal by@25' in capsys.readouterr().out
    with pytest.raises(SystemExit):
        compare_learners.main(['--boards', 'drawn:3'])


def test_compare_learners_options(compare_learners, tmp_path):
    out = tmp_path / 'result.json'
    code = compare_learners.main(['--scenario', 'narrow_passage', '--seeds', '2', '--episodes', '5',
                                  '--checkpoints', '5', '--algorithms', 'foql', '--points', 'outline',
                                  '--set', 'collision=bounce', '--set', 'max_steps_per_episode=50', '--json', str(out)])
    result = json.loads(out.read_text())
    assert code == 0 and list(result['algorithms']) == ['foql']
    assert result['config']['collision'] == 'bounce' and result['config']['max_steps_per_episode'] == 50
    with pytest.raises(SystemExit):
        compare_learners.main(['--algorithms', 'dqn'])
    with pytest.raises(SystemExit):
        compare_learners.main(['--set', 'colour=red'])


@pytest.mark.parametrize('name', ['narrow_passage', 'cluttered_room'])
def test_shipped_scenarios_are_solvable(compare_learners, name):
    """Both extra scenarios trigger an avoidance whose board has a safe path that FOQL finds."""
    from nao_foql_planner.planning import plan
    from nao_foql_sim.scenario import load_scenario
    scenario = load_scenario(name)
    points, robot, goal, _ = compare_learners.avoidance_problem(scenario)
    result = plan(points, robot, goal, 'foql', max_episodes=300, seed=0)
    assert result.success, result.message
    # the robot (0.3 m wide) passes every real surface with room to spare
    assert scenario.clearance(result.path_xy).min() > 0.15


def test_figures_are_written(tmp_path, paper_board):
    runs = {'foql': runs_of([[-1, 21], [21, 21]], [[30, 40], [20, 25]])}
    path = GreedyPath(states=(paper_board.start, paper_board.start + 1), outcome='collision')
    written = [plot_memberships(PAPER_FIS, tmp_path / 'a.png'), plot_fis_surface(PAPER_FIS, tmp_path / 'b.png'),
               plot_paths(paper_board, {'foql': path}, 'title', tmp_path / 'c.png'),
               plot_path_steps(runs, 21, tmp_path / 'd.png'), plot_tentative_steps(runs, tmp_path / 'e.png')]
    for png in written:
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('mode', [['--seeds', '6', '--episodes', '30', '--checkpoints', '10,30'],
                                  ['--boards', 'random:4', '--seeds', '2', '--episodes', '30', '--checkpoints', '25']])
def test_jobs_share_the_work_out_and_change_no_result(compare_learners, tmp_path, mode):
    results = []
    for jobs in ('1', '3'):
        out = tmp_path / f'jobs{jobs}.json'
        assert compare_learners.main(mode + ['--jobs', jobs, '--json', str(out)]) == 0
        result = json.loads(out.read_text())
        result.get('reference', {}).pop('plan_ms', None)  # timings, not results
        for board in result.get('board_list', []):
            board.pop('astar_plan_ms')
        results.append(result)
    assert results[0] == results[1]
    with pytest.raises(SystemExit):
        compare_learners.main(['--jobs', '0'])
