"""FastSLAM 1.0 (Montemerlo et al. 2002) with unknown data association, vectorised over particles.

The state lives in arrays, not in per-particle objects: poses (3, M), log
weights (M,), and for L landmark slots per particle the EKF means (2, M, L),
covariances (2, 2, M, L), ids, match counters, existence evidence and an
`active` mask (M, L). L grows (at least doubling) when a particle needs more slots.
Resampling gathers particles with np.take and fancy indexing, which copy, so resampled
particles never share landmark state. Components come first, as in models.py.

Per scan, each particle associates every observation by maximum likelihood
among its landmarks inside the Mahalanobis gate, each landmark taking at most
one observation per scan (a scan sees a landmark once, so two close landmarks
are not merged by one scan). Because matched landmarks are then distinct, all
innovations can be computed against the prior landmark state at once; this is
exactly the sequential FastSLAM update, without a Python loop over particles.
An observation beyond `new_landmark_gate` of all of a particle's landmarks
starts a new one; one between the two gates only weighs the particle.

Every landmark carries an existence counter (Probabilistic Robotics, Thrun,
Burgard and Fox, table 13.3, tau): +1 when matched, -1 when it lies in the
perceptual range but is not matched; below zero it is removed from that
particle. The perceptual range is the field of view and range less margins
and, when the scan's coverage is given, only where the beams reached the
landmark: one hidden behind something nearer, or under unknown beams, is not
missed. The counter is capped (max_evidence), so a landmark that is gone
leaves after at most max_evidence + 1 scans that should have seen it.

Moving bodies (issue 12). A body the extractor takes for a landmark (a leg,
a trolley: narrower than its 0.4 m) and that walks must neither become a
landmark nor drag the pose. Three rules, measured on the synthetic world
with a 0.1 m-radius body crossing the course at 0.3 m/s
(tests/fastslam/test_moving_returns.py; pose RMSE median 0.08 m and up to
0.13 m with the body before them, 0.046 m and at most 0.055 m after, 0.038 m
without the body):
- a landmark whose matched observation lies farther than static_radius_m
  from where the landmark was first seen is dropped (a walker drifts, a
  pole does not); its next sighting starts a new, provisional one;
- a landmark weighs the particles only once confirmed (confirm_observations
  matches, also the publishing threshold): a walker at 0.3 m/s leaves the
  association gate or the static radius within about 4 scans, before it
  weighs anything;
- observations beyond landmark_max_range_m (4 m) are not used: there a
  walker's few beams and wide gates kept it matched long enough to be
  confirmed. A body that walks out of that range leaves its last link
  behind; nothing it leaves lies within the robot's reach (the test says
  so).

Association distances add the pose uncertainty of the particle cloud to the
FastSLAM 1.0 innovation covariance S = H P H^T + R: a close landmark is seen so
precisely that a particle's pose error of a centimetre would otherwise push
the observation out of the gate and start a duplicate. The importance weights
use S itself, as FastSLAM 1.0 prescribes.

Only the (particle, observation, landmark) pairs that a cheap Euclidean test
finds possibly inside the new-landmark gate get exact terms, so an update costs
about K L box tests plus exact work on roughly M K pairs.
"""
import math
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np
from filterpy.monte_carlo import systematic_resample

from nao_fastslam.geometry import relative_pose, wrap_angle
from nao_fastslam.models import (expected_observations, landmark_from_observation, pose_jacobian, predict_observations,
                                 sample_motion, sensor_poses)

LOG_2PI = math.log(2.0 * math.pi)
PREFILTER_SCALE = 2.0
RUNTIME_FIELDS = ('association_gate', 'new_landmark_gate')  # reconfigure() may change these while running


@dataclass(frozen=True)
class FastSlamConfig:
    """Every setting of the filter; the node maps its ROS parameters one to one onto these fields."""

    particles: int = 100
    q: float = 0.02  # motion noise std per 0.1 m of travel (Eq. 1, the simulator's convention)
    range_std: float = 0.02  # measurement noise used when update() gets no covariances [m]
    bearing_std: float = 0.01  # [rad]
    association_gate: float = 9.21  # squared Mahalanobis distance; chi-square, 2 dof, 99 %
    new_landmark_gate: float = 18.42  # chi-square, 2 dof, 99.99 %: farther from every landmark = new landmark
    confirm_observations: int = 7  # matches after which a landmark is published (landmarks()) and weighs particles
    max_evidence: int = 20  # cap of the existence counter: a vanished landmark goes after max_evidence + 1 misses
    static_radius_m: float = 0.12  # a landmark observed farther than this from where it was first seen is moving
    landmark_max_range_m: float = 4.0  # observations beyond this range are not used (too coarse to tell a walker)
    resample_threshold: float = 0.5  # resample when the effective sample size < this fraction of particles
    laser_offset: tuple = (0.0, 0.0, 0.0)  # base_link -> laser [x, y, yaw]
    sensor_max_range: float = 5.6  # [m]
    sensor_fov: float = math.radians(240.0)  # total field of view, centred on the laser x axis [rad]
    visibility_margin_m: float = 0.3  # a landmark counts as missed only this far inside the range limit
    visibility_margin_rad: float = 0.1  # ... and the field of view (with a scan's coverage, see _in_view)
    initial_pose: tuple = (0.0, 0.0, 0.0)  # map frame origin is the start pose
    initial_landmark_capacity: int = 8
    seed: int | None = 0

    def __post_init__(self):
        _require_int(self, 'particles', minimum=1)
        for name in ('range_std', 'bearing_std', 'association_gate', 'new_landmark_gate', 'sensor_max_range',
                     'sensor_fov', 'static_radius_m', 'landmark_max_range_m'):
            _require_number(self, name, positive=True)
        for name in ('q', 'visibility_margin_m', 'visibility_margin_rad', 'resample_threshold'):
            _require_number(self, name, positive=False)
        if self.new_landmark_gate < self.association_gate:
            raise ValueError(f'new_landmark_gate must be >= association_gate ({self.association_gate}), '
                             f'got {self.new_landmark_gate!r}')
        if self.resample_threshold > 1.0:
            raise ValueError(f'resample_threshold must be in [0, 1], got {self.resample_threshold!r}')
        if self.sensor_fov > 2.0 * math.pi:
            raise ValueError(f'sensor_fov must be in (0, 2 pi] rad, got {self.sensor_fov!r}')
        for name in ('confirm_observations', 'max_evidence', 'initial_landmark_capacity'):
            _require_int(self, name, minimum=1)
        for name in ('laser_offset', 'initial_pose'):
            _require_pose(name, getattr(self, name))
        if self.seed is not None:
            _require_int(self, 'seed', minimum=0)


def _require_int(config, name, minimum):
    value = getattr(config, name)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f'{name} must be an integer >= {minimum}, got {value!r}')


def _require_number(config, name, positive):
    value = getattr(config, name)
    valid = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
    if not (valid and math.isfinite(value) and (value > 0.0 if positive else value >= 0.0)):
        raise ValueError(f'{name} must be a finite number {"> 0" if positive else ">= 0"}, got {value!r}')


def _require_pose(name, value):
    try:
        pose = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        pose = None
    if pose is None or pose.shape != (3,) or not np.all(np.isfinite(pose)):
        raise ValueError(f'{name} must be three finite numbers [x, y, yaw], got {value!r}')
    return pose


@dataclass(frozen=True, eq=False)
class LandmarkEstimate:
    """One landmark of the highest-weight particle, in the layout of nao_foql_msgs/Landmark."""

    id: int
    position: np.ndarray  # (2,) map frame [m]
    covariance: np.ndarray  # (2, 2) [m^2]
    observations: int  # times matched, the creating observation included
    evidence: int  # existence counter (table 13.3's tau)


class FastSlam:
    """FastSLAM 1.0 filter; see the module docstring. Calls with NaN/inf input return False, state unchanged."""

    def __init__(self, config: FastSlamConfig = FastSlamConfig()):
        if not isinstance(config, FastSlamConfig):
            raise ValueError(f'config must be a FastSlamConfig, got {type(config).__name__}')
        self._config = config
        self.reset()

    @property
    def config(self) -> FastSlamConfig:
        return self._config

    def reconfigure(self, config: FastSlamConfig) -> None:
        """Take a config that differs from the current one only in RUNTIME_FIELDS, which shape no state."""
        if not isinstance(config, FastSlamConfig):
            raise ValueError(f'config must be a FastSlamConfig, got {type(config).__name__}')
        fixed = [field.name for field in fields(FastSlamConfig) if field.name not in RUNTIME_FIELDS]
        changed = [name for name in fixed if getattr(config, name) != getattr(self._config, name)]
        if changed:
            raise ValueError(f'{", ".join(changed)} cannot change while the filter runs')
        self._config = config

    def reset(self, pose=None) -> None:
        """Return to the just-constructed state (same seed), all particles at `pose` or the configured initial pose."""
        config = self._config
        start = _require_pose('pose', config.initial_pose if pose is None else pose)
        particles, capacity = config.particles, config.initial_landmark_capacity
        self._poses = np.repeat(start[:, None], particles, axis=1)
        self._poses[2] = wrap_angle(self._poses[2])
        self._log_weights = np.zeros(particles)
        self._means = np.zeros((2, particles, capacity))
        self._origins = np.zeros((2, particles, capacity))
        self._covariances = _identities((particles, capacity))
        self._active = np.zeros((particles, capacity), dtype=bool)
        self._ids = np.full((particles, capacity), -1, dtype=np.int64)
        self._matches = np.zeros((particles, capacity), dtype=np.int64)
        self._evidence = np.zeros((particles, capacity), dtype=np.int64)
        self._next_id = 0
        self._best = 0
        motion_seed, resampling_seed = np.random.SeedSequence(config.seed).spawn(2)
        self._rng = np.random.default_rng(motion_seed)
        self._resampling_state = np.random.RandomState(resampling_seed.generate_state(1)[0]).get_state()

    def predict(self, body_increment) -> bool:
        """Move every particle by an odometry increment [dx, dy, dtheta] in the body frame (Eq. 1)."""
        body_increment = np.asarray(body_increment, dtype=float)
        if body_increment.shape != (3,):
            raise ValueError(f'body_increment must have shape (3,), got {body_increment.shape}')
        if not np.all(np.isfinite(body_increment)):
            return False
        self._poses = sample_motion(self._poses, body_increment, self._config.q, self._rng)
        return True

    def predict_from_odom(self, previous_pose, pose) -> bool:
        """Predict with the increment between two consecutive odometry poses [x, y, yaw] (odom frame)."""
        previous_pose, pose = np.asarray(previous_pose, dtype=float), np.asarray(pose, dtype=float)
        for name, value in (('previous_pose', previous_pose), ('pose', pose)):
            if value.shape != (3,):
                raise ValueError(f'{name} must have shape (3,), got {value.shape}')
        if not (np.all(np.isfinite(previous_pose)) and np.all(np.isfinite(pose))):
            return False
        return self.predict(relative_pose(previous_pose, pose))

    def update(self, observations, covariances=None, coverage=None) -> bool:
        """Correct with K laser observations [range, bearing] (K, 2), laser frame, and their covariances (K, 2, 2).

        covariances=None uses diag(range_std^2, bearing_std^2) for all.
        coverage (scan_landmarks.ScanCoverage: angle_min, angle_increment and
        per beam the range it saw free space to) limits where landmarks count
        as missed; None: everywhere in the field of view and range. K = 0
        changes only the existence counters of the landmarks missed.
        """
        observations, noise = self._checked_observations(observations, covariances)
        if observations is None:
            return False
        near = observations[0] <= self._config.landmark_max_range_m
        observations, noise = observations[:, near], noise[:, :, near]
        reach = _checked_reach(coverage, self._config.visibility_margin_rad)
        laser = sensor_poses(self._poses, self._config.laser_offset)
        in_view = self._active & self._in_view(expected_observations(laser[:, :, None], self._means), reach)
        count = observations.shape[1]
        if count == 0:
            self._count_evidence(in_view, np.zeros(self._active.shape, dtype=bool))
            return True
        pairs = self._candidate_pairs(laser, self.estimate()[1], observations, noise)
        match = self._associate(pairs, count)
        nearest = self._nearest_within_new_landmark_gate(pairs, count)
        self._log_weights += self._log_likelihood_of_scan(match, nearest, pairs, noise)
        self._update_matched(match, pairs)
        matched = np.zeros(self._active.shape, dtype=bool)
        matched.reshape(-1, copy=False)[pairs.flat[match[match >= 0]]] = True
        self._count_evidence(in_view, matched)
        self._drop_moving(match, pairs)
        self._add_landmarks((match < 0) & (nearest < 0), laser, observations, noise)
        self._resample_if_degenerate()
        return True

    def estimate(self):
        """Weighted mean pose [x, y, theta] (circular mean heading) and its 3x3 covariance across particles."""
        weights = self.weights()
        position = self._poses[:2] @ weights
        heading = math.atan2(np.sin(self._poses[2]) @ weights, np.cos(self._poses[2]) @ weights)
        mean = np.array([position[0], position[1], heading])
        residual = self._poses - mean[:, None]
        residual[2] = wrap_angle(residual[2])
        covariance = (residual * weights) @ residual.T
        return mean, 0.5 * (covariance + covariance.T)

    def landmarks(self, include_provisional: bool = False, particle: int | None = None) -> list:
        """Landmarks of the highest-weight particle (or of the given particle index), ordered by id.

        Provisional landmarks (matched fewer than confirm_observations times)
        are left out unless asked for: they may be spurious returns.
        """
        if particle is None:
            particle = self._best
        elif isinstance(particle, bool) or not isinstance(particle, (int, np.integer)) or not (
                0 <= particle < self._config.particles):
            raise ValueError(f'particle must be an index in [0, {self._config.particles}), got {particle!r}')
        keep = self._active[particle].copy()
        if not include_provisional:
            keep &= self._matches[particle] >= self._config.confirm_observations
        slots = np.flatnonzero(keep)
        slots = slots[np.argsort(self._ids[particle, slots])]
        return [LandmarkEstimate(id=int(self._ids[particle, slot]), position=self._means[:, particle, slot].copy(),
                                 covariance=self._covariances[:, :, particle, slot].copy(),
                                 observations=int(self._matches[particle, slot]),
                                 evidence=int(self._evidence[particle, slot])) for slot in slots]

    def particles(self) -> np.ndarray:
        """Copy of the particle poses, one [x, y, theta] row per particle (M, 3)."""
        return self._poses.T.copy()

    def weights(self) -> np.ndarray:
        """Normalised particle weights (M,)."""
        weights = np.exp(self._log_weights - self._log_weights.max())
        return weights / weights.sum()

    def effective_sample_size(self) -> float:
        """1 / sum(w^2): how many particles effectively carry the estimate."""
        return float(1.0 / np.sum(self.weights() ** 2))

    def _checked_observations(self, observations, covariances):
        """Observations (2, K) and covariances (2, 2, K) component first, or (None, None) if not finite."""
        observations = np.asarray(observations, dtype=float)
        if observations.ndim != 2 or observations.shape[1] != 2:
            raise ValueError(f'observations must have shape (K, 2) [range, bearing], got {observations.shape}')
        count = len(observations)
        if covariances is None:
            covariances = np.broadcast_to(np.diag([self._config.range_std ** 2, self._config.bearing_std ** 2]),
                                          (count, 2, 2))
        covariances = np.asarray(covariances, dtype=float)
        if covariances.shape != (count, 2, 2):
            raise ValueError(f'covariances must have shape ({count}, 2, 2), got {covariances.shape}')
        if not (np.all(np.isfinite(observations)) and np.all(np.isfinite(covariances))):
            return None, None
        if np.any(observations[:, 0] <= 0.0):
            raise ValueError(f'observations must have ranges > 0, got {observations[:, 0].min()!r}')
        determinant = covariances[:, 0, 0] * covariances[:, 1, 1] - covariances[:, 0, 1] * covariances[:, 1, 0]
        if (not np.allclose(covariances[:, 0, 1], covariances[:, 1, 0]) or np.any(covariances[:, 0, 0] <= 0.0)
                or np.any(determinant <= 0.0)):
            raise ValueError('covariances must be symmetric positive definite 2x2 matrices')
        return observations.T.copy(), np.moveaxis(covariances, 0, -1).copy()

    def _in_view(self, expected, reach):
        """Landmark slots (M, L) that the laser should have seen, from their expected [range, bearing].

        With a scan's reach, only where every beam within visibility_margin_rad
        of the bearing saw free space (reach > 0) to within visibility_margin_m
        of the landmark (whose surface is nearer than its centre by its radius):
        a landmark hidden behind something nearer, or under unknown beams, is
        not missed.
        """
        config = self._config
        in_view = ((expected[0] < config.sensor_max_range - config.visibility_margin_m)
                   & (np.abs(expected[1]) < 0.5 * config.sensor_fov - config.visibility_margin_rad))
        if reach is not None:
            seen = reach(expected[1])
            in_view &= (seen > 0.0) & (seen >= expected[0] - config.visibility_margin_m)
        return in_view

    def _candidate_pairs(self, laser, pose_covariance, observations, noise):
        """Exact innovation terms of the pairs that may lie inside the new-landmark gate.

        A pair is kept if the observation, placed in the map with Eq. 2-3, is
        nearer to the landmark than PREFILTER_SCALE times the gate radius of a
        circle that bounds their positional uncertainty (the traces of the
        landmark covariance, of the measurement noise mapped into the map, and
        of the pose uncertainty). Pairs farther away are outside the gate even
        with strongly nonlinear geometry. The test runs first on boxes that
        hold an observation or a landmark slot in all particles (particles are
        mostly copies of each other, so few box pairs pass), then per particle.
        """
        position, to_map = landmark_from_observation(laser[:, :, None], observations[:, None, :])
        lever_x = position[0] - self._poses[0, :, None]
        lever_y = position[1] - self._poses[1, :, None]
        spread = _congruence(to_map, noise)
        observation_reach = PREFILTER_SCALE ** 2 * self._config.new_landmark_gate * (
            spread[0, 0] + spread[1, 1] + pose_covariance[0, 0] + pose_covariance[1, 1]
            + pose_covariance[2, 2] * (lever_x ** 2 + lever_y ** 2)
            + 2.0 * (lever_x * pose_covariance[1, 2] - lever_y * pose_covariance[0, 2]))
        landmark_reach = np.where(self._active, PREFILTER_SCALE ** 2 * self._config.new_landmark_gate
                                  * (self._covariances[0, 0] + self._covariances[1, 1]), -np.inf)
        box_observation, box_slot = np.nonzero(
            _box_gaps_squared(position, self._means, self._active)
            < observation_reach.max(axis=0)[:, None] + landmark_reach.max(axis=0)[None, :])
        gap_squared = ((position[0][:, box_observation] - self._means[0][:, box_slot]) ** 2
                       + (position[1][:, box_observation] - self._means[1][:, box_slot]) ** 2)
        particle, box_pair = np.nonzero(
            gap_squared < observation_reach[:, box_observation] + landmark_reach[:, box_slot])
        observation, slot = box_observation[box_pair], box_slot[box_pair]

        flat = particle * self._active.shape[1] + slot
        laser_of_pair = np.take(laser, particle, axis=1)
        expected, jacobian = predict_observations(laser_of_pair, np.take(self._flat_means(), flat, axis=1))
        innovation = np.take(observations, observation, axis=1) - expected
        innovation[1] = wrap_angle(innovation[1])
        prior = np.take(self._flat_covariances(), flat, axis=2)
        innovation_covariance = _congruence(jacobian, prior) + np.take(noise, observation, axis=2)
        to_pose = pose_jacobian(jacobian, np.take(self._poses, particle, axis=1), laser_of_pair)
        association_covariance = innovation_covariance + _congruence(to_pose, pose_covariance)
        distance, log_det = _mahalanobis(innovation, innovation_covariance)
        association_distance, association_log_det = _mahalanobis(innovation, association_covariance)
        observed_at = position[:, particle, observation]
        return _Pairs(particle, observation, slot, flat, observed_at, innovation, jacobian, prior, innovation_covariance,
                      distance, log_det, association_distance, association_log_det)

    def _flat_means(self):
        """View (never a copy) of the landmark means with particle and slot merged, (2, M L), to take and scatter."""
        return self._means.reshape(2, -1, copy=False)

    def _flat_covariances(self):
        return self._covariances.reshape(2, 2, -1, copy=False)

    def _associate(self, pairs, count):
        """Pair index matched to each (particle, observation), or -1: maximum likelihood among free gated slots.

        Observations are served in order, each taking its best slot not taken by
        an earlier one in the same particle: the sequential FastSLAM update.
        """
        match = np.full((self._config.particles, count), -1, dtype=np.int64)
        taken = np.zeros(self._active.shape, dtype=bool)
        score = -0.5 * (pairs.association_distance + pairs.association_log_det)
        gated = np.flatnonzero(pairs.association_distance <= self._config.association_gate)
        gated = gated[np.argsort(pairs.observation[gated].astype(np.int16), kind='stable')]
        bounds = np.searchsorted(pairs.observation[gated], np.arange(count + 1))
        for k in range(count):
            options = gated[bounds[k]:bounds[k + 1]]
            options = options[~taken[pairs.particle[options], pairs.slot[options]]]
            chosen = options[_best_in_each_run(pairs.particle[options], score[options])]
            match[pairs.particle[chosen], k] = chosen
            taken[pairs.particle[chosen], pairs.slot[chosen]] = True
        return match

    def _nearest_within_new_landmark_gate(self, pairs, count):
        """Pair index of each (particle, observation)'s nearest landmark inside the new-landmark gate, or -1."""
        nearest = np.full((self._config.particles, count), -1, dtype=np.int64)
        inside = np.flatnonzero(pairs.association_distance < self._config.new_landmark_gate)
        group = pairs.particle[inside] * count + pairs.observation[inside]
        chosen = inside[_best_in_each_run(group, -pairs.association_distance[inside])]
        nearest[pairs.particle[chosen], pairs.observation[chosen]] = chosen
        return nearest

    def _log_likelihood_of_scan(self, match, nearest, pairs, noise):
        """Log importance-weight factor of the scan per particle (M,): log p(z | particle pose, particle map).

        A matched observation contributes its innovation likelihood. An
        unmatched one contributes that of its nearest landmark with the distance
        clipped at the new-landmark gate, and one with no landmark that near the
        likelihood of the measurement noise at that gate. So the factor falls
        steadily with the distance: a particle whose pose does not fit its map
        is penalised, not rewarded with a fresh landmark.
        """
        gate = self._config.new_landmark_gate
        noise_log_det = np.log(noise[0, 0] * noise[1, 1] - noise[0, 1] ** 2)
        value = np.broadcast_to(-0.5 * (gate + noise_log_det), match.shape).copy()
        confirmed = self._matches.reshape(-1, copy=False)[pairs.flat] >= self._config.confirm_observations
        for pair_index, clip in ((nearest, gate), (match, np.inf)):
            particle, observation = np.nonzero(pair_index >= 0)
            chosen = pair_index[particle, observation]
            weighs = confirmed[chosen]     # a provisional landmark (perhaps a walking body) weighs nothing yet
            value[particle[weighs], observation[weighs]] = -0.5 * (np.minimum(pairs.distance[chosen[weighs]], clip)
                                                                   + pairs.log_det[chosen[weighs]])
        return (value - LOG_2PI).sum(axis=1)

    def _update_matched(self, match, pairs):
        """EKF update of every matched landmark: m += K v, P -= K S K^T (kept exactly symmetric)."""
        chosen = match[match >= 0]
        flat = pairs.flat[chosen]
        prior = np.take(pairs.prior, chosen, axis=2)
        innovation_covariance = np.take(pairs.innovation_covariance, chosen, axis=2)
        jacobian_transposed = np.take(pairs.jacobian, chosen, axis=2).swapaxes(0, 1)
        gain = _product(_product(prior, jacobian_transposed), _inverse_2x2(innovation_covariance))
        innovation = np.take(pairs.innovation, chosen, axis=1)
        self._flat_means()[:, flat] += _product(gain, innovation[:, None])[:, 0]
        self._flat_covariances()[:, :, flat] = prior - _congruence(gain, innovation_covariance)
        self._matches.reshape(-1, copy=False)[flat] += 1

    def _drop_moving(self, match, pairs):
        """Remove the landmarks whose matched observation lies farther than static_radius_m from where they were
        first seen: a body that walks is no landmark (its next sighting starts a new, provisional one)."""
        chosen = match[match >= 0]
        drift = np.hypot(*(np.take(pairs.observed_at, chosen, axis=1)
                           - np.take(self._origins.reshape(2, -1, copy=False), pairs.flat[chosen], axis=1)))
        moving = pairs.flat[chosen[drift > self._config.static_radius_m]]
        self._active.reshape(-1, copy=False)[moving] = False
        self._ids.reshape(-1, copy=False)[moving] = -1

    def _count_evidence(self, in_view, matched):
        """Table 13.3: tau + 1 if matched, - 1 if in the perceptual range but not matched; remove below zero."""
        self._evidence += matched.astype(np.int64) - (in_view & ~matched)
        np.minimum(self._evidence, self._config.max_evidence, out=self._evidence)
        dropped = self._active & (self._evidence < 0)
        self._active &= ~dropped
        self._ids[dropped] = -1

    def _add_landmarks(self, create, laser, observations, noise):
        """Start a landmark (Eq. 2-3) for each (particle, observation) marked in create (M, K)."""
        if not create.any():
            return
        self._ensure_capacity(int((self._active.sum(axis=1) + create.sum(axis=1)).max()))
        free_first = np.argsort(self._active, axis=1, kind='stable')
        rank = np.cumsum(create, axis=1) - 1
        particle, observation = np.nonzero(create)
        slot = free_first[particle, rank[particle, observation]]
        position, jacobian = landmark_from_observation(laser[:, particle], observations[:, observation])
        creating = create.any(axis=0)
        ids = self._next_id + np.cumsum(creating) - 1
        self._next_id += int(creating.sum())
        self._means[:, particle, slot] = position
        self._origins[:, particle, slot] = position
        self._covariances[:, :, particle, slot] = _congruence(jacobian, noise[:, :, observation])
        self._ids[particle, slot] = ids[observation]
        self._matches[particle, slot] = 1
        self._evidence[particle, slot] = 1
        self._active[particle, slot] = True

    def _ensure_capacity(self, required):
        """Grow the landmark slot arrays, at least doubling them, to `required` slots per particle."""
        capacity = self._active.shape[1]
        if required <= capacity:
            return
        extra = max(required, 2 * capacity) - capacity
        particles = self._config.particles
        self._means = np.concatenate([self._means, np.zeros((2, particles, extra))], axis=-1)
        self._origins = np.concatenate([self._origins, np.zeros((2, particles, extra))], axis=-1)
        self._covariances = np.concatenate([self._covariances, _identities((particles, extra))], axis=-1)
        self._active = np.concatenate([self._active, np.zeros((particles, extra), dtype=bool)], axis=1)
        self._ids = np.concatenate([self._ids, np.full((particles, extra), -1, dtype=np.int64)], axis=1)
        self._matches = np.concatenate([self._matches, np.zeros((particles, extra), dtype=np.int64)], axis=1)
        self._evidence = np.concatenate([self._evidence, np.zeros((particles, extra), dtype=np.int64)], axis=1)

    def _resample_if_degenerate(self):
        """Resample (systematic) when the effective sample size drops below resample_threshold * M."""
        self._log_weights -= self._log_weights.max()
        weights = self.weights()
        best = int(np.argmax(weights))
        if 1.0 / np.sum(weights ** 2) < self._config.resample_threshold * self._config.particles:
            indices = self._systematic_indices(weights)
            self._poses = np.take(self._poses, indices, axis=1)
            self._means = np.take(self._means, indices, axis=1)
            self._origins = np.take(self._origins, indices, axis=1)
            self._covariances = np.take(self._covariances, indices, axis=2)
            self._active = self._active[indices]
            self._ids = self._ids[indices]
            self._matches = self._matches[indices]
            self._evidence = self._evidence[indices]
            self._log_weights = np.zeros(self._config.particles)
            best = int(np.flatnonzero(indices == best)[0])
        self._best = best

    def _systematic_indices(self, weights):
        """filterpy's systematic resampling, drawing from this filter's own seeded stream.

        Systematic resampling uses one random offset, so a particle of weight w
        gets floor(M w) or ceil(M w) copies: the least resampling noise of the
        schemes filterpy offers, and the best particle always survives.
        filterpy draws from numpy's global generator; swapping our state in and
        out keeps the filter reproducible and leaves other users of the global
        generator undisturbed.
        """
        outer_state = np.random.get_state()
        np.random.set_state(self._resampling_state)
        try:
            return systematic_resample(weights)
        finally:
            self._resampling_state = np.random.get_state()
            np.random.set_state(outer_state)


def _checked_reach(coverage, half_width):
    """None, or reach(bearings): the least range seen by the beams within half_width [rad] of each bearing.

    Bearings map onto the scan's beams (wrapped, so that reversed and 360
    degree scans work); beyond either end of the scan nothing is seen: reach 0.
    """
    if coverage is None:
        return None
    angle_min, increment = float(coverage.angle_min), float(coverage.angle_increment)
    ranges = np.asarray(coverage.reach, dtype=float)
    if not (math.isfinite(angle_min) and math.isfinite(increment) and increment != 0.0) or ranges.ndim != 1:
        raise ValueError(f'coverage must have a finite angle_min, a finite non-zero angle_increment and 1-D reach, '
                         f'got {angle_min!r}, {increment!r}, shape {ranges.shape}')
    width = math.ceil(half_width / abs(increment))
    padded = np.pad(np.where(np.isnan(ranges), 0.0, ranges), width)
    window_min = np.lib.stride_tricks.sliding_window_view(padded, 2 * width + 1).min(axis=-1)

    def reach(bearings):
        beam = np.rint(np.mod((bearings - angle_min) * math.copysign(1.0, increment), 2.0 * math.pi)
                       / abs(increment)).astype(np.int64)
        return np.where(beam < len(ranges), window_min[np.minimum(beam, len(ranges) - 1)], 0.0)

    return reach


class _Pairs(NamedTuple):
    """Candidate (particle, observation, landmark slot) pairs: index arrays (N,) and component-first terms."""

    particle: np.ndarray
    observation: np.ndarray
    slot: np.ndarray
    flat: np.ndarray  # particle * L + slot
    observed_at: np.ndarray  # (2, N) the observation placed in the map from the particle's pose (Eq. 2-3)
    innovation: np.ndarray  # (2, N)
    jacobian: np.ndarray  # (2, 2, N) H = dz/dm
    prior: np.ndarray  # (2, 2, N) landmark covariance P
    innovation_covariance: np.ndarray  # (2, 2, N) S = H P H^T + R of FastSLAM 1.0
    distance: np.ndarray  # squared Mahalanobis distance under S
    log_det: np.ndarray  # log |S|
    association_distance: np.ndarray  # ... under S plus the pose uncertainty of the particle cloud
    association_log_det: np.ndarray


def _identities(shape):
    """Identity 2 x 2 matrices, component first (2, 2, *shape)."""
    identity = np.zeros((2, 2) + tuple(np.atleast_1d(shape)))
    identity[0, 0] = identity[1, 1] = 1.0
    return identity


def _product(a, b):
    """Matrix product of component-first stacks, a (n, p, ...) and b (p, q, ...) or a plain (p, q) matrix."""
    out = np.empty((a.shape[0], b.shape[1]) + np.broadcast_shapes(a.shape[2:], b.shape[2:]))
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            out[i, j] = _dot(a[i], b[:, j])
    return out


def _congruence(a, b):
    """a b a^T for component-first stacks of 2 x n matrices a and symmetric n x n matrices b; exactly symmetric."""
    product = _product(a, b)
    out = np.empty((2, 2) + product.shape[2:])
    out[0, 0] = _dot(product[0], a[0])
    out[0, 1] = out[1, 0] = _dot(product[0], a[1])
    out[1, 1] = _dot(product[1], a[1])
    return out


def _dot(row, column):
    """Sum over the first axis of row * column: one entry of a matrix product, component first."""
    total = row[0] * column[0]
    for k in range(1, len(row)):
        total += row[k] * column[k]
    return total


def _inverse_2x2(matrices):
    """Inverse of component-first stacks of 2 x 2 matrices, in closed form."""
    inverse = np.empty_like(matrices)
    inverse[0, 0], inverse[1, 1] = matrices[1, 1], matrices[0, 0]
    inverse[0, 1], inverse[1, 0] = -matrices[0, 1], -matrices[1, 0]
    inverse /= matrices[0, 0] * matrices[1, 1] - matrices[0, 1] * matrices[1, 0]
    return inverse


def _mahalanobis(innovation, covariance):
    """Squared Mahalanobis distances and log determinants of innovations (2, N) under covariances (2, 2, N)."""
    s00, s01, s11 = covariance[0, 0], covariance[0, 1], covariance[1, 1]
    determinant = s00 * s11 - s01 * s01
    v0, v1 = innovation
    return (s11 * v0 * v0 - 2.0 * s01 * v0 * v1 + s00 * v1 * v1) / determinant, np.log(determinant)


def _box_gaps_squared(points, centres, active):
    """Squared gaps (K, L) between the bounding box of each observation over particles and that of each slot.

    points (2, M, K) are the observations placed in the map by every particle,
    centres (2, M, L) the landmark means; free slots are infinitely far.
    """
    total = 0.0
    for axis in (0, 1):
        slot_low = np.where(active, centres[axis], np.inf).min(axis=0)
        slot_high = np.where(active, centres[axis], -np.inf).max(axis=0)
        gap = np.maximum(slot_low[None, :] - points[axis].max(axis=0)[:, None],
                         points[axis].min(axis=0)[:, None] - slot_high[None, :])
        total = total + np.maximum(gap, 0.0) ** 2
    return total


def _best_in_each_run(keys, values):
    """Position of the (first) largest value in each run of equal consecutive keys."""
    if len(keys) == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.flatnonzero(np.concatenate([[True], keys[1:] != keys[:-1]]))
    lengths = np.diff(np.append(starts, len(keys)))
    is_best = np.flatnonzero(values == np.repeat(np.maximum.reduceat(values, starts), lengths))
    run = np.repeat(np.arange(len(starts)), lengths)[is_best]
    return is_best[np.concatenate([[True], run[1:] != run[:-1]])]
