"""Accuracy on the seeded synthetic world of the paper's experiment, against dead reckoning (issue 4)."""
import numpy as np
import pytest

from nao_fastslam.fastslam import FastSlamConfig
from nao_fastslam.synthetic import paper_world, run_filter, simulate

SEEDS = range(10)
LIMIT_M = 0.05


def run_seeds(sensor):
    world = paper_world()
    return [run_filter(simulate(world, seed, sensor), FastSlamConfig(laser_offset=world.laser_offset, seed=seed))
            for seed in SEEDS]


def report(capsys, sensor, results):
    with capsys.disabled():
        print(f'\nFastSLAM on the paper world ({sensor} sensor), pose RMSE [m] per seed:')
        print('  fastslam       ' + ' '.join(f'{result.slam_rmse_m:.3f}' for result in results))
        print('  dead reckoning ' + ' '.join(f'{result.dead_reckoning_rmse_m:.3f}' for result in results))


def test_seed_zero_meets_the_issue_limits():
    world = paper_world()
    result = run_filter(simulate(world, 0), FastSlamConfig(laser_offset=world.laser_offset, seed=0))
    assert result.slam_rmse_m < LIMIT_M
    assert np.all(result.landmark_errors_m < LIMIT_M)
    assert len(result.filter.landmarks()) == len(world.landmarks)


@pytest.mark.parametrize('sensor', ['range_bearing', 'laser_scan'])
def test_accuracy_over_seeds_beats_dead_reckoning(sensor, capsys):
    results = run_seeds(sensor)
    report(capsys, sensor, results)
    slam = np.array([result.slam_rmse_m for result in results])
    dead_reckoning = np.array([result.dead_reckoning_rmse_m for result in results])
    assert np.median(slam) < LIMIT_M and np.percentile(slam, 90) < LIMIT_M
    assert np.median(slam) < 0.5 * np.median(dead_reckoning)
    for result in results:
        assert np.all(result.landmark_errors_m < LIMIT_M)
        assert len(result.filter.landmarks()) == len(paper_world().landmarks), 'one map entry per real landmark'
