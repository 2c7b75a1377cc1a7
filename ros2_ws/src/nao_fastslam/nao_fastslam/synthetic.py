"""A seeded synthetic world like the paper's experiment, for tests and benchmarks (not used by the node).

Three landmarks: the two obstacles near (0.6, 0.1) and (1.3, -0.3) and a pole
at (1.0, 0.8); the robot walks open loop from (0, 0) to (2, 0) round the
obstacles at 0.1 m/s, with odometry at 10 Hz. The odometry reports the
commanded increments exactly; the truth adds the paper's noise n_t (Eq. 1,
q = 0.02 per 0.1 m) through the filter's own motion model, driven by an
independent random stream, so truth and filter share one convention.

The sensor is either an ideal range-bearing sensor with Gaussian noise and a
limited field of view, or a simulated laser scan (ray casting against the
landmark circles) that goes through extract_landmarks. The laser also sees
the world's movers: circles that walk at constant velocity (a person's leg, a
small trolley), which are not landmarks and must not become ones.
"""
import math
from dataclasses import dataclass, field

import numpy as np

from nao_fastslam.fastslam import FastSlam, FastSlamConfig
from nao_fastslam.geometry import compose, wrap_angle
from nao_fastslam.models import expected_observations, sample_motion, sensor_poses
from nao_fastslam.scan_landmarks import ScanLandmarkConfig, extract_landmarks

SENSORS = ('range_bearing', 'laser_scan')


@dataclass(frozen=True)
class SyntheticWorld:
    """Landmarks, path and sensor of a synthetic run."""

    landmarks: tuple = ((0.6, 0.1), (1.3, -0.3), (1.0, 0.8))
    landmark_radii: tuple = (0.1, 0.1, 0.04)
    waypoints: tuple = ((0.0, 0.0), (0.4, -0.15), (0.8, -0.12), (1.1, 0.05), (1.6, 0.05), (2.0, 0.0))
    q: float = 0.02
    speed: float = 0.1  # [m/s]
    turn_rate: float = 0.5  # [rad/s]
    rate_hz: float = 10.0
    laser_offset: tuple = (0.05, 0.0, 0.0)
    range_std: float = 0.02  # [m]
    bearing_std: float = 0.01  # range-bearing sensor [rad]
    max_range: float = 5.6
    fov: float = math.radians(240.0)
    beam_count: int = 667  # laser_scan sensor: beams spread over fov
    range_min: float = 0.02
    movers: tuple = ()  # ((x, y), (vx, vy), radius) at step 0: circles the laser sees moving, never landmarks

    def circles_at(self, step):
        """Centres (N, 2) and radii (N,) of every circle the laser sees at this step: landmarks, then movers."""
        time_s = step / self.rate_hz
        centres = [tuple(landmark) for landmark in self.landmarks]
        centres += [(x + vx * time_s, y + vy * time_s) for (x, y), (vx, vy), _ in self.movers]
        radii = tuple(self.landmark_radii) + tuple(radius for _, _, radius in self.movers)
        return np.asarray(centres, dtype=float).reshape(-1, 2), np.asarray(radii, dtype=float)


@dataclass
class SyntheticRun:
    """What a run produced: truth and odometry (T + 1, 3) and, per step, the laser observations."""

    world: SyntheticWorld
    true_poses: np.ndarray
    odom_poses: np.ndarray
    observations: list = field(default_factory=list)  # (K, 2) per step, laser frame
    covariances: list = field(default_factory=list)  # (K, 2, 2) per step
    coverages: list = field(default_factory=list)  # ScanCoverage per step (laser_scan), else None


def paper_world() -> SyntheticWorld:
    """The world of the paper's experiment (the defaults of SyntheticWorld)."""
    return SyntheticWorld()


def random_world(landmark_count, extent_m, seed) -> SyntheticWorld:
    """A world of landmark_count poles spread over a square of side extent_m round the paper's path (benchmarks)."""
    rng = np.random.default_rng(seed)
    centre = np.array([1.0, 0.0])
    landmarks = centre + rng.uniform(-0.5 * extent_m, 0.5 * extent_m, size=(landmark_count, 2))
    return SyntheticWorld(landmarks=tuple(map(tuple, landmarks)), landmark_radii=(0.05,) * landmark_count)


def commanded_increments(world: SyntheticWorld) -> np.ndarray:
    """Body-frame increments (N, 3) that walk the waypoints: turn in place to each leg, then walk it."""
    step_length = world.speed / world.rate_hz
    max_turn = world.turn_rate / world.rate_hz
    waypoints = np.asarray(world.waypoints, dtype=float)
    heading = 0.0
    increments = []
    for start, end in zip(waypoints[:-1], waypoints[1:]):
        leg = end - start
        turn = float(wrap_angle(math.atan2(leg[1], leg[0]) - heading))
        turn_steps = math.ceil(abs(turn) / max_turn)
        increments += [(0.0, 0.0, turn / turn_steps)] * turn_steps
        heading += turn
        length = float(np.hypot(*leg))
        full_steps = int(length // step_length)
        increments += [(step_length, 0.0, 0.0)] * full_steps
        remainder = length - full_steps * step_length
        if remainder > 1e-9:
            increments.append((remainder, 0.0, 0.0))
    return np.array(increments)


def simulate(world: SyntheticWorld, seed: int, sensor: str = 'range_bearing',
             scan_config: ScanLandmarkConfig = ScanLandmarkConfig()) -> SyntheticRun:
    """Walk the world's path once: truth with Eq. 1 noise, exact odometry, and a sensor reading per step."""
    if sensor not in SENSORS:
        raise ValueError(f'sensor must be one of {SENSORS}, got {sensor!r}')
    motion_seed, sensor_seed = np.random.SeedSequence(seed).spawn(2)
    motion_rng, sensor_rng = np.random.default_rng(motion_seed), np.random.default_rng(sensor_seed)
    true_poses, odom_poses = [np.zeros(3)], [np.zeros(3)]
    for increment in commanded_increments(world):
        true_poses.append(sample_motion(true_poses[-1], increment, world.q, motion_rng))
        odom_poses.append(compose(odom_poses[-1], increment))
    run = SyntheticRun(world, np.array(true_poses), np.array(odom_poses))
    for step, pose in enumerate(run.true_poses):
        laser_pose = sensor_poses(pose, world.laser_offset)
        if sensor == 'range_bearing':
            observations, covariances = _range_bearing_reading(world, laser_pose, sensor_rng)
            coverage = None
        else:
            observations, covariances, coverage = extract_landmarks(
                simulate_scan(world, laser_pose, sensor_rng, step), -0.5 * world.fov,
                world.fov / (world.beam_count - 1), world.range_min, world.max_range, scan_config)
        run.observations.append(observations)
        run.covariances.append(covariances)
        run.coverages.append(coverage)
    return run


def _range_bearing_reading(world, laser_pose, rng):
    """Noisy [range, bearing] (K, 2) of the landmarks inside the field of view and range, and their covariances."""
    expected = expected_observations(laser_pose, np.asarray(world.landmarks, dtype=float).T)
    visible = (expected[0] <= world.max_range) & (np.abs(expected[1]) <= 0.5 * world.fov)
    noise_std = np.array([world.range_std, world.bearing_std])
    observations = expected[:, visible].T + rng.normal(size=(int(visible.sum()), 2)) * noise_std
    observations[:, 1] = wrap_angle(observations[:, 1])
    covariances = np.tile(np.diag(noise_std ** 2), (len(observations), 1, 1))
    return observations, covariances


def simulate_scan(world: SyntheticWorld, laser_pose, rng, step=0) -> np.ndarray:
    """Ranges of a scan over the field of view, cast against the landmark circles and the movers where they are
    at this step; +inf where nothing is hit."""
    angles = laser_pose[2] + np.linspace(-0.5 * world.fov, 0.5 * world.fov, world.beam_count)
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    centres, radii = world.circles_at(step)
    centres = centres - laser_pose[:2]
    along = directions @ centres.T
    discriminant = along ** 2 - (np.sum(centres ** 2, axis=1) - radii ** 2)
    with np.errstate(invalid='ignore'):
        hit_range = np.where(discriminant >= 0.0, along - np.sqrt(discriminant), np.inf)
    hit_range = np.where(hit_range > 0.0, hit_range, np.inf).min(axis=1)
    noisy = hit_range + rng.normal(size=hit_range.shape) * world.range_std
    return np.where(noisy < world.max_range, noisy, np.inf)


@dataclass
class FilterRun:
    """Filter estimates along a synthetic run, with the accuracy measures the issue asks for."""

    estimates: np.ndarray  # (T + 1, 3)
    filter: FastSlam
    slam_rmse_m: float
    dead_reckoning_rmse_m: float
    landmark_errors_m: np.ndarray  # per true landmark, distance to the nearest confirmed estimate


def run_filter(run: SyntheticRun, config: FastSlamConfig) -> FilterRun:
    """Feed a run through FastSlam as the node would (predict from odometry, then update) and score it."""
    slam = FastSlam(config)
    estimates = []
    for step in range(len(run.true_poses)):
        if step > 0:
            slam.predict_from_odom(run.odom_poses[step - 1], run.odom_poses[step])
        slam.update(run.observations[step], run.covariances[step], run.coverages[step])
        estimates.append(slam.estimate()[0])
    estimates = np.array(estimates)
    mapped = np.array([landmark.position for landmark in slam.landmarks()]).reshape(-1, 2)
    return FilterRun(estimates, slam, position_rmse(estimates, run.true_poses),
                     position_rmse(run.odom_poses, run.true_poses),
                     landmark_errors(mapped, np.asarray(run.world.landmarks, dtype=float)))


def position_rmse(poses, true_poses) -> float:
    """Root mean square position error over a trajectory [m]."""
    error = np.asarray(poses)[:, :2] - np.asarray(true_poses)[:, :2]
    return float(np.sqrt(np.mean(np.sum(error ** 2, axis=1))))


def landmark_errors(estimated, true_landmarks) -> np.ndarray:
    """For each true landmark, the distance to the nearest estimated one (inf if none was mapped)."""
    if len(estimated) == 0:
        return np.full(len(true_landmarks), np.inf)
    distances = np.linalg.norm(true_landmarks[:, None, :] - estimated[None, :, :], axis=-1)
    return distances.min(axis=1)
