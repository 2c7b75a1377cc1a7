"""scripts/fpi_noise.py: JSON summary, plots, --path-json, memory-length table."""
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / 'scripts' / 'fpi_noise.py'
METRICS = ('rms_position_error_m', 'final_position_error_m', 'rms_heading_error_rad')


@pytest.fixture(scope='module')
def noise():
    spec = importlib.util.spec_from_file_location('fpi_noise', SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_summary_json_and_figures_are_written(noise, tmp_path, capsys):
    summary_file = tmp_path / 'noise.json'
    noise.main(['--seeds', '2', '--json', str(summary_file), '--plot', str(tmp_path / 'img')])
    summary = json.loads(summary_file.read_text())
    assert summary['q'] == 0.02 and summary['seeds'] == 2
    assert set(summary['controllers']) == {'none', 'fpi', 'pi', 'p'}
    for entry in summary['controllers'].values():
        assert all(np.isfinite(entry[key]) and entry[key] > 0.0 for key in METRICS)
    for name in ('fig10_trajectories.png', 'fig11_errors.png'):
        assert (tmp_path / 'img' / name).stat().st_size > 10_000
    capsys.readouterr()


def test_path_json_replaces_the_built_in_path(noise, tmp_path, capsys):
    path_file = tmp_path / 'path.json'
    path_file.write_text(json.dumps([[0.0, 0.0], [0.5, 0.0], [0.5, 0.5]]))
    summary_file = tmp_path / 'noise.json'
    noise.main(['--seeds', '1', '--path-json', str(path_file), '--json', str(summary_file)])
    assert json.loads(summary_file.read_text())['path_length_m'] == pytest.approx(1.0)
    capsys.readouterr()


def test_same_seed_gives_the_same_run(noise):
    first = noise.simulate(noise.AVOIDANCE_PATH, noise.PAPER_GAINS, 0.02, 7)
    second = noise.simulate(noise.AVOIDANCE_PATH, noise.PAPER_GAINS, 0.02, 7)
    np.testing.assert_array_equal(first['actual'], second['actual'])


def test_pose_estimate_noise_changes_the_run(noise):
    exact = noise.simulate(noise.AVOIDANCE_PATH, noise.PAPER_GAINS, 0.02, 0)
    noisy = noise.simulate(noise.AVOIDANCE_PATH, noise.PAPER_GAINS, 0.02, 0, pose_noise=(0.02, 0.02))
    assert not np.array_equal(exact['actual'], noisy['actual'])


def test_memory_table_step_error_shrinks_with_length_and_vanishes_at_the_default(noise):
    errors = [noise.step_integral_error(length, 0.1, 0.1, 30.0) for length in (10, 100, 200, 300)]
    assert errors == sorted(errors, reverse=True)
    assert errors[-1] < 1e-3
