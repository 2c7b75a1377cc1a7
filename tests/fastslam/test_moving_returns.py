"""Moving returns (issue 12): a body the laser extracts like a landmark, walking through the view, must not
become a landmark nor drag the pose estimate. The laser-scan synthetic world, with and without the mover."""
import dataclasses

import numpy as np
import pytest

from nao_fastslam.fastslam import FastSlamConfig
from nao_fastslam.synthetic import paper_world, run_filter, simulate

SEEDS = range(6)
# A 0.1 m-radius body (a leg, a trolley: inside the extractor's 0.4 m width) crossing the robot's course at
# 0.3 m/s, 0.6-1.2 m ahead of it for most of the run, and one walking down the course toward the robot.
MOVERS = {
    'crossing': (((1.5, -1.5), (0.0, 0.3), 0.1),),
    'oncoming': (((2.6, 0.35), (-0.3, 0.0), 0.1),),
}


def runs(movers):
    world = dataclasses.replace(paper_world(), movers=movers)
    return [run_filter(simulate(world, seed, 'laser_scan'), FastSlamConfig(laser_offset=world.laser_offset, seed=seed))
            for seed in SEEDS]


def distances(points, others):
    """For each point, the distance to the nearest of others (inf without others)."""
    if not len(others):
        return np.full(len(points), np.inf)
    return np.min(np.hypot(*(points[:, None, :] - others[None, :, :]).transpose(2, 0, 1)), axis=1)


@pytest.mark.parametrize('kind', sorted(MOVERS))
def test_a_moving_body_becomes_no_landmark_and_does_not_drag_the_pose(kind, capsys):
    still, moving = runs(()), runs(MOVERS[kind])
    with capsys.disabled():
        print(f'\nFastSLAM pose RMSE [m], {kind} mover / none: '
              + ' '.join(f'{m.slam_rmse_m:.3f}/{s.slam_rmse_m:.3f}' for m, s in zip(moving, still)))
    world = paper_world()
    for seed, result in zip(SEEDS, moving):
        mapped = np.array([lm.position for lm in result.filter.landmarks()]).reshape(-1, 2)
        near_real = distances(mapped, np.asarray(world.landmarks)) < 0.05
        assert near_real.sum() == len(world.landmarks), f'seed {seed}: every real landmark, once'
        # Known limit: the body walking out of the laser's range (5.6 m) leaves its last sightings there, matched
        # with the wide gates of that range; nothing the robot comes near (its marking range, 4 m) is adopted.
        phantoms = mapped[~near_real]
        walked = simulate(dataclasses.replace(world, movers=MOVERS[kind]), seed, 'laser_scan').true_poses[:, :2]
        assert np.all(distances(phantoms, walked) > 4.0), f'seed {seed}: a landmark on the mover: {phantoms}'
        assert result.slam_rmse_m < 0.06      # before static_radius_m and the confirmed-only weights: up to 0.128
    assert np.median([m.slam_rmse_m for m in moving]) < np.median([s.slam_rmse_m for s in still]) + 0.01


# --- the rules, at their thresholds ---------------------------------------------------------------------------

def observed(x, y):
    """[range, bearing] (1, 2) of a point seen exactly from the origin, heading +x."""
    return np.array([[np.hypot(x, y), np.arctan2(y, x)]])


@pytest.mark.parametrize('last_step, kept', [(0.1199, True), (0.1201, False)])
def test_a_landmark_seen_farther_than_static_radius_from_where_it_began_is_dropped(last_step, kept):
    from nao_fastslam.fastslam import FastSlam
    slam = FastSlam(FastSlamConfig(particles=1, q=0.0))
    wide = np.array([np.diag([0.1 ** 2, 0.1 ** 2])])        # a coarse sensor: the association gate keeps it
    for y in (0.0, 0.03, 0.06, 0.09, last_step):              # a body stepping 3 cm per scan across the view
        slam.update(observed(1.5, y), wide)
    landmarks = slam.landmarks(include_provisional=True)
    assert (len(landmarks) == 1 and landmarks[0].observations == 5) == kept
    if not kept:
        assert not landmarks                                    # dropped; its next sighting starts a new one
        slam.update(observed(1.5, last_step + 0.03), wide)
        assert slam.landmarks(include_provisional=True)[0].observations == 1


@pytest.mark.parametrize('distance, used', [(4.0, True), (4.0001, False)])
def test_observations_beyond_landmark_max_range_are_not_used(distance, used):
    from nao_fastslam.fastslam import FastSlam
    slam = FastSlam(FastSlamConfig(particles=1, q=0.0))
    slam.update(observed(distance, 0.0))
    assert len(slam.landmarks(include_provisional=True)) == int(used)


def test_a_landmark_weighs_the_particles_only_once_confirmed():
    from nao_fastslam.fastslam import FastSlam
    slam = FastSlam(FastSlamConfig(particles=30, q=0.05, seed=2, confirm_observations=4, resample_threshold=0.0))
    for step in range(7):
        slam.predict([0.05, 0.0, 0.0])
        slam.update(observed(1.5 - 0.05 * (step + 1), 0.2))
        spread = np.ptp(slam.weights())
        # matched 1, 2, 3 times before this scan: weighs nothing; matched 4 times (confirmed) it does
        assert (spread == 0.0) == (step < 4), (step, spread)
