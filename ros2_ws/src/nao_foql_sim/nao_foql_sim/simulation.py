"""The simulated NAO in its room, stepped in sim time: what the sim node publishes comes from here.

One `step()` advances one control period (1/control_rate_hz, default 20 ms):
the watchdog, the walker (true pose with the paper's noise, odometry without),
the gait, the pybullet pose, the moving obstacles placed at the new sim time
(motion.py, kinematic), the collision check (by kind, collisions.py); every
scan period (0.1 s at 10 Hz) the step also returns a laser scan taken at the
new pose, moving obstacles where they are at that sim time.

The moving obstacles run on their own clock, in sim time: it starts at the
beginning of the first control step in which the robot walks (obstacle_clock
'first_motion', the default), or at sim time 0 ('sim_start'). Before it
starts they stand at their waypoint 0. The bringup's start-up (node imports,
numba compiles, discovery) takes a varying amount of sim time before the goal
is given (60 s measured on this machine at factor 0, the clock running at
real time while no command comes), so a person "timed to meet the robot" can
only be timed from the robot's first step. A reset re-arms the clock (the
obstacles go back to waypoint 0 and wait for the next first step), so a run
after a reset repeats the first one. Nothing here
reads a wall clock, so a run is fully determined by the scenario, the config
(its seed included) and the commands; pacing.py holds the node's steps to
wall time and to the commands.
"""
from dataclasses import dataclass, field
import math
from math import isfinite
import time
from typing import NamedTuple

import numpy as np

from nao_foql_sim.collisions import CollisionMonitor
from nao_foql_sim.laser import HeadLaser, LaserSpec
from nao_foql_sim.robot_model import JOINT_NAMES, base_to_laser
from nao_foql_sim.walker import PlanarState, Walker, WalkLimits
from nao_foql_sim.world import MODELS, World


OBSTACLE_CLOCKS = ('first_motion', 'sim_start')


@dataclass(frozen=True)
class SimConfig:
    """Everything about a run that is not the scenario."""

    control_rate_hz: float = 50.0
    laser: LaserSpec = field(default_factory=LaserSpec)
    limits: WalkLimits = field(default_factory=WalkLimits)
    motion_noise_q: float | None = None   # None: the scenario's motion_noise_q
    command_timeout_s: float = 0.5
    contact_margin_m: float = 0.005
    seed: int = 0
    gui: bool = False
    model: str = 'primitive'
    ray_threads: int = 1
    obstacle_clock: str = 'first_motion'   # or 'sim_start': when the moving obstacles' clock starts

    def __post_init__(self):
        if not (isfinite(self.control_rate_hz) and self.control_rate_hz > 0.0):
            raise ValueError(f'control_rate_hz must be a finite number > 0, got {self.control_rate_hz!r}')
        ratio = self.control_rate_hz / self.laser.rate_hz
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(f'control_rate_hz must be a whole multiple of the laser rate '
                             f'({self.laser.rate_hz!r} Hz), got {self.control_rate_hz!r}')
        if self.motion_noise_q is not None and not (isfinite(self.motion_noise_q) and self.motion_noise_q >= 0.0):
            raise ValueError(f'motion_noise_q must be None or a finite number >= 0, got {self.motion_noise_q!r}')
        if self.obstacle_clock not in OBSTACLE_CLOCKS:
            raise ValueError(f'obstacle_clock must be one of {OBSTACLE_CLOCKS}, got {self.obstacle_clock!r}')
        if self.model not in MODELS:
            raise ValueError(f'model must be one of {MODELS}, got {self.model!r}')
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f'seed must be an int >= 0, got {self.seed!r}')
        if not isinstance(self.ray_threads, int) or self.ray_threads < 0:
            raise ValueError(f'ray_threads must be an int >= 0 (0: let Bullet decide), got {self.ray_threads!r}')

    @property
    def control_period(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def steps_per_scan(self) -> int:
        return round(self.control_rate_hz / self.laser.rate_hz)


class SimStatus(NamedTuple):
    sim_time: float
    collisions: int           # contacts the robot moved into (collisions.ROBOT_MOVING)
    min_clearance: float      # m, smallest robot-obstacle surface distance so far; inf: none within 1 m
    touching: int             # obstacles in contact now
    collisions_hit_standing: int = 0   # a moving obstacle into the robot standing still (collisions.HIT_STANDING)
    obstacle_clock_start: float = math.nan   # sim time at which the moving obstacles' clock started; NaN: not yet


class Contact(NamedTuple):
    """A collision that started: when, with what, of which kind (collisions.py), the robot's true place."""
    sim_time: float
    body: str                 # e.g. 'obstacle 1 (moving box)', 'landmark 0 (pole)'
    kind: str                 # collisions.ROBOT_MOVING or collisions.HIT_STANDING
    x: float                  # the robot's true position (world frame) [m]
    y: float


class ObstacleState(NamedTuple):
    """A moving obstacle's true state at the current sim time, world (scenario) frame."""
    index: int                # its index in scenario.obstacles
    obstacle: object          # the scenario.Obstacle (shape and size)
    x: float
    y: float
    vx: float
    vy: float


class Simulation:
    """A scenario's world, the walking NAO and its head laser, advanced one control period per step()."""

    def __init__(self, scenario, config: SimConfig = SimConfig()):
        self.scenario = scenario
        self.config = config
        self.motion_noise_q = scenario.motion_noise_q if config.motion_noise_q is None else config.motion_noise_q
        self.world = World(scenario, gui=config.gui, model=config.model)
        try:
            self.laser_offset = base_to_laser()
            self.collision_monitor = CollisionMonitor(self.world.client, self.world.robot_id,
                                                      self.world.collidable_ids, contact_margin=config.contact_margin_m)
            self._step_count = 0
            self._start_run()
        except BaseException:
            self.world.close()
            raise

    def _start_run(self) -> None:
        motion_seed, laser_seed = np.random.SeedSequence(self.config.seed).spawn(2)
        start = self.scenario.start
        self.walker = Walker((start.x, start.y, start.yaw), self.motion_noise_q, np.random.default_rng(motion_seed),
                             self.config.limits, self.config.command_timeout_s)
        self.laser = HeadLaser(self.world.client, self.config.laser, np.random.default_rng(laser_seed),
                               self.config.ray_threads)
        self.collision_monitor.reset()
        self.contacts = []          # Contact of every collision that started this run, in order
        self._obstacle_epoch = 0.0 if self.config.obstacle_clock == 'sim_start' else None
        self._pose_robot()
        self.world.move_obstacles(self.obstacle_time)
        self._check_collisions()

    @property
    def dt(self) -> float:
        return self.config.control_period

    @property
    def sim_time(self) -> float:
        """Seconds of simulated time since the start (counted in whole steps, so it never drifts)."""
        return self._step_count * self.config.control_period

    @property
    def obstacle_time(self) -> float:
        """Seconds on the moving obstacles' clock (the t of motion.py and of the scenario geometry helpers):
        sim time since the clock started, 0 before it."""
        return 0.0 if self._obstacle_epoch is None else self.sim_time - self._obstacle_epoch

    @property
    def obstacle_clock_start(self) -> float:
        """Sim time at which the moving obstacles' clock started; NaN while it has not."""
        return math.nan if self._obstacle_epoch is None else self._obstacle_epoch

    @property
    def collisions(self) -> int:
        return self.collision_monitor.count

    @property
    def collisions_hit_standing(self) -> int:
        return self.collision_monitor.hit_standing_count

    @property
    def min_clearance(self) -> float:
        return self.collision_monitor.min_clearance

    @property
    def joint_names(self) -> tuple:
        return JOINT_NAMES

    def set_command(self, vx: float, vy: float, wz: float, t: float | None = None) -> None:
        """A /cmd_vel: body-frame velocity (m/s, rad/s) received at sim time t (default: now)."""
        self.walker.command(vx, vy, wz, self.sim_time if t is None else t)

    def step(self) -> np.ndarray | None:
        """Advance one control period; return the scan taken at its end when one is due, else None."""
        self.walker.advance(self.sim_time, self.dt)
        if self._obstacle_epoch is None and any(self.walker.odometry()[3:]):
            self._obstacle_epoch = self.sim_time   # the robot's first step starts the obstacles' clock
        self._step_count += 1
        self._pose_robot()
        self.world.move_obstacles(self.obstacle_time)
        self._check_collisions()
        if self._step_count % self.config.steps_per_scan == 0:
            return self.scan()
        return None

    def _moving_velocities(self) -> dict:
        """{pybullet body id: (vx, vy)} of the moving obstacles at the current sim time."""
        t = self.obstacle_time
        return {body: tuple(obstacle.motion.velocity(t)) for body, obstacle in self.world.moving}

    def moving_obstacles(self) -> list[ObstacleState]:
        """True states of the moving obstacles at the current sim time (world frame). Evaluation and viewers only."""
        t = self.obstacle_time
        states = []
        for index, obstacle in enumerate(self.scenario.obstacles):
            if obstacle.moving:
                (x, y), (vx, vy) = obstacle.motion.position(t), obstacle.motion.velocity(t)
                states.append(ObstacleState(index, obstacle, float(x), float(y), float(vx), float(vy)))
        return states

    def _pose_robot(self) -> None:
        truth = self.walker.ground_truth()
        self.world.set_robot_state(truth.x, truth.y, truth.yaw, self.walker.joint_positions())

    def scan_origin(self) -> tuple[float, float, float]:
        """The true laser position (world frame) now."""
        truth = self.walker.ground_truth()
        c, s = np.cos(truth.yaw), np.sin(truth.yaw)
        ox, oy, oz = self.laser_offset
        return (truth.x + c * ox - s * oy, truth.y + s * ox + c * oy, oz)

    def scan(self) -> np.ndarray:
        """Ranges of one scan from the true laser pose now (beam order of config.laser). A laser inside a body
        (one walked through the robot, which is never pushed) reads too close on every beam, as a covered
        laser does: Bullet skips the shape that holds a ray's start, so its rays would read free."""
        origin = self.scan_origin()
        if self.scenario.encloses(origin, t=self.obstacle_time):
            return np.full(self.config.laser.beam_count, -np.inf)
        return self.laser.scan(origin, self.walker.ground_truth().yaw)

    def odometry(self) -> PlanarState:
        """What the robot believes: pose in `odom` (origin = start pose), commanded body velocity."""
        return self.walker.odometry()

    def _check_collisions(self):
        truth = self.walker.ground_truth()
        started = self.collision_monitor.update(truth[3:], self._moving_velocities(), robot_yaw=truth[2])
        for body, kind in self.collision_monitor.events[len(self.collision_monitor.events) - started:]:
            self.contacts.append(Contact(self.sim_time, self._body_name(body), kind, float(truth.x), float(truth.y)))

    def _body_name(self, body: int) -> str:
        """How a log line names a collidable body: its place in the scenario."""
        if body in self.world.obstacle_ids:
            index = self.world.obstacle_ids.index(body)
            obstacle = self.scenario.obstacles[index]
            return f'obstacle {index} ({"moving " if obstacle.moving else ""}{obstacle.shape})'
        return f'landmark {self.world.pole_ids.index(body)} (pole)'

    def ground_truth(self) -> PlanarState:
        """The true pose in the scenario (world) frame and the true body velocity. Evaluation only."""
        return self.walker.ground_truth()

    def joint_positions(self) -> np.ndarray:
        """Joint angles (JOINT_NAMES order) of the current gait frame."""
        return self.walker.joint_positions()

    def status(self) -> SimStatus:
        return SimStatus(self.sim_time, self.collisions, self.min_clearance, len(self.collision_monitor.touching),
                         self.collisions_hit_standing, self.obstacle_clock_start)

    def reset(self) -> None:
        """Back to the start pose with zero odometry, a fresh noise stream from the seed and no collisions.

        Sim time keeps running so that /clock never goes backwards; the moving obstacles' clock is re-armed
        (back to waypoint 0 until the robot's next first step; with obstacle_clock 'sim_start' they run on).
        """
        self._start_run()

    def draw_path(self, points_xy) -> None:
        """GUI only: show a path, (x, y) in the world frame."""
        self.world.draw_path(points_xy)

    def draw_landmarks(self, points_xy) -> None:
        """GUI only: mark landmark positions, (x, y) in the world frame."""
        self.world.draw_markers('landmarks', points_xy)

    def close(self) -> None:
        self.world.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()


def bench_sim(runs: int = 5, sim_seconds: float = 20.0, scenario_name: str = 'paper_two_obstacles') -> dict:
    """Headless speed of the simulator walking with the 10 Hz scan (section `sim` of scripts/bench.py).

    Each run walks the scenario for sim_seconds at 0.1 m/s, re-commanded every
    0.1 s as a controller would; real_time_factor is the median over runs of
    sim time / wall time, the per-step and per-scan costs are medians too.
    """
    from nao_foql_sim.scenario import load_scenario

    scenario = load_scenario(scenario_name)
    factors, step_ms, scan_ms = [], [], []
    for run in range(runs):
        with Simulation(scenario, SimConfig(seed=run)) as simulation:
            steps = round(sim_seconds / simulation.dt)
            started = time.perf_counter()
            for index in range(steps):
                if index % simulation.config.steps_per_scan == 0:
                    simulation.set_command(0.1, 0.0, 0.05)
                simulation.step()
            wall = time.perf_counter() - started
            factors.append(simulation.sim_time / wall)
            step_ms.append(1e3 * wall / steps)
            scan_started = time.perf_counter()
            for _ in range(20):
                simulation.scan()
            scan_ms.append(1e3 * (time.perf_counter() - scan_started) / 20)
    return {
        'real_time_factor': float(np.median(factors)),
        'real_time_factor_min': float(np.min(factors)),
        'step_ms_median': float(np.median(step_ms)),
        'scan_ms_median': float(np.median(scan_ms)),
        'control_rate_hz': SimConfig().control_rate_hz,
        'scan_rate_hz': SimConfig().laser.rate_hz,
        'runs': runs,
        'sim_seconds_per_run': sim_seconds,
    }
