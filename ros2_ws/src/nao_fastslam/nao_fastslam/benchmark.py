"""Benchmark of section `fastslam` for scripts/bench.py: update time and accuracy on the synthetic world."""
import time

import numpy as np

from nao_fastslam.fastslam import FastSlam, FastSlamConfig
from nao_fastslam.synthetic import paper_world, random_world, run_filter, simulate

ACCURACY_SEEDS = range(20)


def time_updates(world, particles, seed, warm_up_steps):
    """Median and 95th percentile [ms] of predict + update (association, EKF, resampling) per step.

    The first warm_up_steps build the map and are not timed, so the timed
    steps run with the map in place. Also returns the mean number of
    observations per timed step and the landmarks mapped at the end.
    """
    run = simulate(world, seed)
    slam = FastSlam(FastSlamConfig(particles=particles, laser_offset=world.laser_offset, seed=seed))
    slam.update(run.observations[0], run.covariances[0])
    durations, observation_counts = [], []
    for step in range(1, len(run.true_poses)):
        start = time.perf_counter()
        slam.predict_from_odom(run.odom_poses[step - 1], run.odom_poses[step])
        slam.update(run.observations[step], run.covariances[step])
        elapsed = time.perf_counter() - start
        if step > warm_up_steps:
            durations.append(1e3 * elapsed)
            observation_counts.append(len(run.observations[step]))
    landmark_count = len(slam.landmarks(include_provisional=True))
    return (float(np.median(durations)), float(np.percentile(durations, 95)),
            float(np.mean(observation_counts)), landmark_count)


def bench_fastslam() -> dict:
    """Timings at 100 particles x 3 landmarks and 1000 x 50, and RMSE of FastSLAM vs dead reckoning."""
    small_median, small_p95, small_observations, _ = time_updates(paper_world(), 100, seed=0, warm_up_steps=20)
    large_world = random_world(50, extent_m=8.0, seed=0)
    large_median, large_p95, large_observations, large_landmarks = time_updates(
        large_world, 1000, seed=0, warm_up_steps=20)
    world = paper_world()
    slam_rmse, dead_reckoning_rmse, landmark_error = [], [], []
    for seed in ACCURACY_SEEDS:
        result = run_filter(simulate(world, seed), FastSlamConfig(laser_offset=world.laser_offset, seed=seed))
        slam_rmse.append(result.slam_rmse_m)
        dead_reckoning_rmse.append(result.dead_reckoning_rmse_m)
        landmark_error.append(result.landmark_errors_m.max())
    return {
        'update_ms_100x3': small_median,
        'update_ms_100x3_p95': small_p95,
        'observations_per_update_100x3': small_observations,
        'update_ms_1000x50': large_median,
        'update_ms_1000x50_p95': large_p95,
        'observations_per_update_1000x50': large_observations,
        'landmarks_mapped_1000x50': large_landmarks,
        'rmse_m': float(np.median(slam_rmse)),
        'rmse_m_p90': float(np.percentile(slam_rmse, 90)),
        'dead_reckoning_rmse_m': float(np.median(dead_reckoning_rmse)),
        'dead_reckoning_rmse_m_p90': float(np.percentile(dead_reckoning_rmse, 90)),
        'landmark_error_max_m_median': float(np.median(landmark_error)),
        'accuracy_runs': len(ACCURACY_SEEDS),
    }
