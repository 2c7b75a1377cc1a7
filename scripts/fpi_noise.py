#!/usr/bin/env python3
"""The paper's noise experiment (section 4, Fig. 10-11): walking drift with and without PI^alpha.

An omnidirectional walker (vx, vy, wz in its own frame, like ALMotion.move)
follows an avoidance path under the paper's motion model R_t = R_{t-1} + u_t + n_t
(Eq. 1, nao_foql_sim.motion_model, q per 0.1 m of travel). Four runs share each
seed's noise: no correction (the open-loop plan), PI^alpha (Eq. 9, kp 0.9,
ki 0.1, alpha 0.1), and as anchors an ordinary PI (alpha = 1) and a P controller.
The controllers see the true pose, as if FastSLAM were exact, unless
--pose-noise-m / --pose-noise-rad add estimate noise. --drift adds a constant
base_link velocity error to every command the walker executes (a walk that veers
systematically, which zero-mean Eq. 1 noise does not model).

    fpi_noise.py --seeds 20 --json fpi_noise.json --plot docs/img/fpi
    fpi_noise.py --memory-sweep memory.json       # accuracy vs GL memory length
"""
import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from nao_foql_sim.motion_model import noisy_increment
from nao_fpi_controller.controller import DEFAULT_MEMORY_S, PAPER_GAINS, AxisGains, FractionalPIController
from nao_fpi_controller.fractional import FractionalIntegrator
from nao_fpi_controller.limits import DEFAULT_WALKING_SPEED_MPS
from nao_fpi_controller.tracker import (DEFAULT_RATE_HZ, DesiredTrajectory, PathTracker, TrackerConfig,
                                        validate_path, wrap_angle)
from progress_bars import progress

# A representative avoidance path of the paper's scenario on the 0.1 m checkerboard:
# below the obstacle near (0.6, 0.1), above the one near (1.3, -0.3), back on the line at x = 1.5.
AVOIDANCE_PATH = np.array(
    [[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.3, -0.1], [0.4, -0.2], [0.5, -0.2], [0.6, -0.2], [0.7, -0.2],
     [0.8, -0.2], [0.9, -0.1], [1.0, 0.0], [1.1, 0.1], [1.2, 0.1], [1.3, 0.1], [1.4, 0.1], [1.5, 0.0],
     [1.6, 0.0], [1.7, 0.0], [1.8, 0.0], [1.9, 0.0], [2.0, 0.0]])
OBSTACLES = ((0.6, 0.1), (1.3, -0.3))
PAPER_Q = 0.02
CONTROLLERS = {
    'none': None,
    'fpi': PAPER_GAINS,
    'pi': AxisGains(kp=PAPER_GAINS.kp, ki=PAPER_GAINS.ki, alpha=1.0),
    'p': AxisGains(kp=PAPER_GAINS.kp, ki=0.0, alpha=1.0),
}
LABELS = {'none': 'no correction', 'fpi': r'PI$^\alpha$ ($\alpha$=0.1)', 'pi': r'PI ($\alpha$=1)', 'p': 'P'}


def walk(pose: np.ndarray, command: np.ndarray, dt: float, q: float, rng: np.random.Generator) -> np.ndarray:
    """Move the walker by one control period of a base_link command, with the Eq. 1 noise."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    vx, vy, wz = command
    increment = np.array([(c * vx - s * vy) * dt, (s * vx + c * vy) * dt, wz * dt])
    moved = pose + noisy_increment(increment, q, rng)
    moved[2] = wrap_angle(moved[2])
    return moved


def simulate(path, gains: AxisGains | None, q: float, seed: int, rate_hz: float = DEFAULT_RATE_HZ,
             speed: float = DEFAULT_WALKING_SPEED_MPS, memory_s: float = DEFAULT_MEMORY_S,
             settle_s: float = 10.0, pose_noise=(0.0, 0.0), drift=(0.0, 0.0, 0.0)) -> dict:
    """Run one walk; return times, true poses, desired poses, whether and when the goal was reached.

    gains None is the open-loop plan: the walker executes the path's velocities in
    its believed (desired) frame and stops when the plan ends.
    """
    dt = 1.0 / rate_hz
    motion_rng = np.random.default_rng([seed, 0])
    estimate_rng = np.random.default_rng([seed, 1])
    trajectory = DesiredTrajectory(path, speed)
    tracker = None
    if gains is not None:
        tracker = PathTracker(TrackerConfig(rate_hz=rate_hz, walking_speed_mps=speed, gains=(gains,) * 3,
                                            memory_s=memory_s))
        tracker.set_path(path, 0.0)
    pose = trajectory.pose(0.0)
    end_time = trajectory.duration + (0.0 if tracker is None else settle_s)
    times, actual, desired = [], [], []
    reached_at = None
    for step in range(int(math.ceil(end_time / dt)) + 1):
        t = step * dt
        if tracker is None:
            progress = min(speed * t, trajectory.length)
            reference = trajectory.pose(progress)
            command = trajectory.body_velocity(progress, dt)
        else:
            estimate = pose + estimate_rng.normal(size=3) * np.array([pose_noise[0], pose_noise[0], pose_noise[1]])
            result = tracker.update(estimate, t)
            reference, command = result.desired_pose, result.velocity
            if result.goal_reached and reached_at is None:
                reached_at = t
        times.append(t)
        actual.append(pose.copy())
        desired.append(reference)
        if reached_at is not None:
            break
        pose = walk(pose, command + np.asarray(drift), dt, q, motion_rng)
    return {'t': np.array(times), 'actual': np.array(actual), 'desired': np.array(desired),
            'goal': trajectory.goal, 'duration': trajectory.duration, 'reached_at': reached_at}


def errors(run: dict):
    """Return the position and heading error (true pose vs desired pose) at every sample."""
    difference = run['desired'] - run['actual']
    return np.hypot(difference[:, 0], difference[:, 1]), wrap_angle(difference[:, 2])


def run_metrics(run: dict) -> dict:
    """RMS errors over the plan's duration (the window every controller shares) and the final error."""
    position, heading = errors(run)
    window = run['t'] <= run['duration'] + 1e-9
    return {'rms_position_error_m': float(np.sqrt(np.mean(position[window] ** 2))),
            'final_position_error_m': float(np.hypot(*(run['actual'][-1, :2] - run['goal']))),
            'rms_heading_error_rad': float(np.sqrt(np.mean(heading[window] ** 2)))}


def experiment(path, q: float, seeds: int, **options) -> tuple[dict, dict]:
    """Run every controller on every seed; return the summary and the runs."""
    runs = {name: [] for name in CONTROLLERS}
    with progress(total=len(CONTROLLERS) * seeds, unit='run', desc='fpi_noise') as bar:
        for name, gains in CONTROLLERS.items():
            for seed in range(seeds):
                runs[name].append(simulate(path, gains, q, seed, **options))
                bar.update()
    summary = {'q': q, 'seeds': seeds, 'path_length_m': DesiredTrajectory(path, 1.0).length, 'controllers': {}}
    for name, controller_runs in runs.items():
        per_seed = [run_metrics(run) for run in controller_runs]
        entry = {}
        for key in per_seed[0]:
            values = np.array([m[key] for m in per_seed])
            entry[key] = float(values.mean())
            entry[f'{key}_std'] = float(values.std(ddof=1)) if seeds > 1 else 0.0
        if CONTROLLERS[name] is not None:
            reached = [run['reached_at'] for run in controller_runs if run['reached_at'] is not None]
            entry['goal_reached_fraction'] = len(reached) / seeds
            entry['mean_time_to_goal_s'] = float(np.mean(reached)) if reached else None
        summary['controllers'][name] = entry
    none = summary['controllers']['none']
    summary['ratio_to_none'] = {
        name: {key: summary['controllers'][name][key] / none[key]
               for key in ('rms_position_error_m', 'final_position_error_m', 'rms_heading_error_rad')}
        for name in CONTROLLERS if name != 'none'}
    return summary, runs


def plot(runs: dict, path: np.ndarray, directory: Path) -> list[Path]:
    """Write Fig. 10 (trajectories without / with PI^alpha) and Fig. 11 (errors over time)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    directory.mkdir(parents=True, exist_ok=True)
    written = []

    figure, axes = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for axis, name, letter in zip(axes, ('none', 'fpi'), 'ab'):
        for index, run in enumerate(runs[name]):
            axis.plot(run['actual'][:, 0], run['actual'][:, 1], color='tab:red' if index == 0 else '0.6',
                      lw=1.4 if index == 0 else 0.6, zorder=3 if index == 0 else 1,
                      label='actual (seed 0)' if index == 0 else ('actual (other seeds)' if index == 1 else None))
        axis.plot(path[:, 0], path[:, 1], 'b.-', lw=1.2, ms=4, label='desired path', zorder=2)
        for centre in OBSTACLES:
            axis.add_patch(plt.Circle(centre, 0.1, color='k', alpha=0.3))
        axis.set_title(f'({letter}) {LABELS[name]}, q = {PAPER_Q}, {len(runs[name])} seeds')
        axis.set_aspect('equal')
        axis.set_ylabel('y [m]')
        axis.grid(alpha=0.3)
        axis.legend(loc='lower right', fontsize=8)
    axes[-1].set_xlabel('x [m]')
    figure.tight_layout()
    written.append(directory / 'fig10_trajectories.png')
    figure.savefig(written[-1], dpi=110)
    plt.close(figure)

    figure, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    grid = runs['none'][0]['t']
    for name in CONTROLLERS:
        position = np.array([np.interp(grid, run['t'], errors(run)[0]) for run in runs[name]])
        heading = np.array([np.interp(grid, run['t'], np.abs(errors(run)[1])) for run in runs[name]])
        for axis, values in zip(axes, (position, heading)):
            line, = axis.plot(grid, values.mean(axis=0), lw=1.5, label=LABELS[name])
            if name in ('none', 'fpi'):
                axis.fill_between(grid, *np.percentile(values, [10, 90], axis=0), color=line.get_color(), alpha=0.15)
    axes[0].set_title('(a) position error |x_D - x_R| (mean over seeds, 10-90 % band)')
    axes[0].set_ylabel('[m]')
    axes[1].set_title('(b) heading error |yaw_D - yaw_R|')
    axes[1].set_ylabel('[rad]')
    axes[1].set_xlabel('t [s]')
    for axis in axes:
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    figure.tight_layout()
    written.append(directory / 'fig11_errors.png')
    figure.savefig(written[-1], dpi=110)
    plt.close(figure)
    return written


def step_integral_error(memory_length: int, alpha: float, sample_time: float, horizon_s: float) -> float:
    """Relative error of the short-memory I^alpha of a unit step at horizon_s against t^alpha / Gamma(1 + alpha)."""
    integrator = FractionalIntegrator([alpha], sample_time, memory_length)
    steps = int(round(horizon_s / sample_time))
    for _ in range(steps + 1):
        value = integrator.step(np.ones(1))[0]
    exact = horizon_s ** alpha / math.gamma(1.0 + alpha)
    return abs(value - exact) / exact


def controller_step_us(memory_length: int, steps: int = 2000) -> float:
    """Median time of one controller step at this memory length."""
    controller = FractionalPIController(memory_length=memory_length)
    error = np.array([0.01, -0.02, 0.03])
    times = np.empty(steps)
    for index in range(steps):
        start = time.perf_counter()
        controller.step(error)
        times[index] = time.perf_counter() - start
    return float(np.median(times) * 1e6)


def memory_sweep(path, q: float, seeds: int, lengths, rate_hz: float) -> list[dict]:
    """Accuracy of the GL integral, closed-loop tracking and step cost against the memory length."""
    sample_time = 1.0 / rate_hz
    rows = []
    for length in progress(lengths, unit='memory length', desc='memory sweep'):
        per_seed = [run_metrics(simulate(path, PAPER_GAINS, q, seed, rate_hz=rate_hz, memory_s=length * sample_time))
                    for seed in range(seeds)]
        rows.append({
            'memory_length': length, 'memory_s': length * sample_time,
            'step_error_rel_30s': step_integral_error(length, PAPER_GAINS.alpha, sample_time, 30.0),
            'step_error_rel_60s': step_integral_error(length, PAPER_GAINS.alpha, sample_time, 60.0),
            'rms_position_error_m': float(np.mean([m['rms_position_error_m'] for m in per_seed])),
            'final_position_error_m': float(np.mean([m['final_position_error_m'] for m in per_seed])),
            'step_us': controller_step_us(length)})
    return rows


def load_path(filename: str | None) -> np.ndarray:
    if filename is None:
        return AVOIDANCE_PATH
    with open(filename) as stream:
        return validate_path(json.load(stream))[:, :2]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seeds', type=int, default=20)
    parser.add_argument('--q', type=float, default=PAPER_Q, help='Eq. 1 noise std per 0.1 m of travel')
    parser.add_argument('--path-json', help='path to follow, [[x, y], ...] in metres (default: the built-in one)')
    parser.add_argument('--rate', type=float, default=DEFAULT_RATE_HZ, help='control rate [Hz]')
    parser.add_argument('--speed', type=float, default=DEFAULT_WALKING_SPEED_MPS, help='walking speed [m/s]')
    parser.add_argument('--memory-s', type=float, default=DEFAULT_MEMORY_S, help='GL memory window [s]')
    parser.add_argument('--pose-noise-m', type=float, default=0.0, help='std of the pose estimate position noise')
    parser.add_argument('--pose-noise-rad', type=float, default=0.0, help='std of the pose estimate heading noise')
    parser.add_argument('--drift', type=float, nargs=3, default=(0.0, 0.0, 0.0), metavar=('VX', 'VY', 'WZ'),
                        help='constant base_link velocity error of the walk [m/s m/s rad/s]')
    parser.add_argument('--json', help='write the summary here')
    parser.add_argument('--plot', help='write fig10_trajectories.png and fig11_errors.png into this directory')
    parser.add_argument('--memory-sweep', metavar='JSON', help='instead: write the memory-length table here')
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f'--seeds must be >= 1, got {args.seeds}')
    path = load_path(args.path_json)
    if args.memory_sweep:
        rows = memory_sweep(path, args.q, args.seeds, (1, 10, 30, 100, 200, 300, 600), args.rate)
        Path(args.memory_sweep).write_text(json.dumps(rows, indent=2) + '\n')
        for row in rows:
            print(json.dumps(row))
        return
    summary, runs = experiment(path, args.q, args.seeds, rate_hz=args.rate, speed=args.speed,
                               memory_s=args.memory_s, pose_noise=(args.pose_noise_m, args.pose_noise_rad),
                               drift=tuple(args.drift))
    summary.update(rate_hz=args.rate, speed_mps=args.speed, memory_s=args.memory_s,
                   pose_noise_m=args.pose_noise_m, pose_noise_rad=args.pose_noise_rad, drift=list(args.drift))
    text = json.dumps(summary, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text + '\n')
    if args.plot:
        for written in plot(runs, path, Path(args.plot)):
            print(f'wrote {written}')


if __name__ == '__main__':
    main()
