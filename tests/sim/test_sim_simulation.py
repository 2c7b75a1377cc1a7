"""The Simulation as the sim node drives it: commands, sim time, scans, odometry vs truth, collisions."""
import importlib.util

import numpy as np
import pybullet
import pytest

from nao_foql_sim.laser import LaserSpec
from nao_foql_sim.motion_model import REFERENCE_STEP_M
from nao_foql_sim.robot_model import JOINT_NAMES
from nao_foql_sim.scenario import Pose2D, load_scenario
from nao_foql_sim.simulation import SimConfig, Simulation, bench_sim
from nao_foql_sim.walker import body_increment, rotate, wrap_angle
from sim_scenarios import cylinder, make_scenario

NOISELESS = SimConfig(motion_noise_q=0.0, laser=LaserSpec(range_noise_std=0.0))


def drive(simulation, command, seconds):
    """Step for `seconds`, re-sending `command` every 0.1 s as the controller does; return the scans."""
    scans = []
    for index in range(round(seconds / simulation.dt)):
        if index % 5 == 0:
            simulation.set_command(*command)
        scan = simulation.step()
        if scan is not None:
            scans.append((simulation.sim_time, scan))
    return scans


def test_sim_time_advances_by_control_steps_and_scans_come_at_10_hz():
    with Simulation(make_scenario(), NOISELESS) as simulation:
        assert simulation.sim_time == 0.0 and simulation.dt == 0.02
        scans = drive(simulation, (0.0, 0.0, 0.0), 2.0)
        assert simulation.sim_time == pytest.approx(2.0)
    times = [t for t, _ in scans]
    np.testing.assert_allclose(times, 0.1 * np.arange(1, 21))
    assert all(scan.shape == (667,) for _, scan in scans)


def test_start_poses_truth_at_the_scenario_start_and_odometry_at_zero():
    scenario = make_scenario(start=Pose2D(0.3, -0.4, 1.0))
    with Simulation(scenario) as simulation:
        truth, odometry = simulation.ground_truth(), simulation.odometry()
    assert (truth.x, truth.y, truth.yaw) == pytest.approx((0.3, -0.4, 1.0))
    assert (odometry.x, odometry.y, odometry.yaw) == (0.0, 0.0, 0.0)


def test_driving_moves_the_true_pose_as_commanded():
    scenario = make_scenario(start=Pose2D(0.5, 0.5, np.pi / 2))
    with Simulation(scenario, NOISELESS) as simulation:
        drive(simulation, (0.1, 0.0, 0.0), 3.0)
        truth, odometry = simulation.ground_truth(), simulation.odometry()
        drive(simulation, (0.0, 0.0, 0.4), 2.0)
        turned = simulation.ground_truth()
    assert (truth.x, truth.y, truth.yaw) == pytest.approx((0.5, 0.8, np.pi / 2), abs=1e-9)
    assert (truth.vx, truth.vy, truth.wz) == pytest.approx((0.1, 0.0, 0.0), abs=1e-9)
    assert (odometry.x, odometry.y, odometry.yaw) == pytest.approx((0.3, 0.0, 0.0), abs=1e-9)
    assert turned.yaw == pytest.approx(np.pi / 2 + 0.8, abs=1e-9)


def test_the_robot_model_in_pybullet_follows_the_true_pose_and_the_gait():
    with Simulation(make_scenario(), NOISELESS) as simulation:
        drive(simulation, (0.1, 0.0, 0.0), 1.3)
        world = simulation.world
        base = np.array(world_base_position(world))
        np.testing.assert_allclose(base[:2], [0.13, 0.0], atol=1e-9)
        np.testing.assert_allclose(world.joint_positions(), simulation.joint_positions(), atol=1e-12)
        assert simulation.joint_names == JOINT_NAMES
        assert np.ptp(simulation.joint_positions()[14:]) > 0.1, 'legs are mid-step'


def world_base_position(world):
    return pybullet.getBasePositionAndOrientation(world.robot_id, physicsClientId=world.client)[0]


def test_odometry_drifts_from_the_truth_with_the_configured_statistics():
    q, command = 0.03, (0.1, 0.0, 0.0)
    with Simulation(make_scenario(motion_noise_q=q), SimConfig(seed=11)) as simulation:
        truths, odometries = [simulation.ground_truth()], [simulation.odometry()]
        for index in range(3000):
            if index % 5 == 0:
                simulation.set_command(*command)
            simulation.step()
            truths.append(simulation.ground_truth())
            odometries.append(simulation.odometry())
    increment = body_increment(np.array(command), simulation.dt)
    np.testing.assert_allclose([odometries[-1].x, odometries[-1].y], [0.1 * 60.0, 0.0], atol=1e-9)
    noise = np.array([[*(rotate(np.array([b.x - a.x, b.y - a.y]), -a.yaw) - increment[:2]),
                       wrap_angle(b.yaw - a.yaw)] for a, b in zip(truths[:-1], truths[1:])])
    expected_std = q * np.sqrt(np.hypot(*increment[:2]) / REFERENCE_STEP_M)
    np.testing.assert_allclose(noise.std(axis=0), expected_std, rtol=0.06)
    heading_drift = truths[-1].yaw - odometries[-1].yaw
    assert heading_drift == pytest.approx(noise[:, 2].sum(), abs=1e-9)
    assert abs(heading_drift) > 0.0


def test_watchdog_stops_the_robot_without_commands():
    with Simulation(make_scenario(), NOISELESS) as simulation:
        simulation.set_command(0.1, 0.0, 0.0)
        for _ in range(100):
            simulation.step()
        assert simulation.ground_truth().x == pytest.approx(0.05, abs=0.1 * simulation.dt + 1e-9)
        assert simulation.odometry().vx == 0.0


def test_collisions_are_counted_once_per_contact():
    scenario = make_scenario([cylinder(0.6, 0.0), cylinder(1.2, 0.05)], goal=(2.5, 0.0))
    with Simulation(scenario, NOISELESS) as simulation:
        drive(simulation, (0.1, 0.0, 0.0), 4.0)
        assert simulation.collisions == 0
        # Toes 0.111 m ahead of base_link (URDF foot box), half a 0.05 m stride further mid-step.
        assert simulation.min_clearance == pytest.approx(0.6 - 0.05 - 0.4 - 0.111 - 0.025, abs=0.01)
        drive(simulation, (0.1, 0.0, 0.0), 1.5)
        assert simulation.collisions == 1
        assert simulation.status().touching == 1
        drive(simulation, (0.1, 0.0, 0.0), 12.0)
        status = simulation.status()
    assert status.collisions == 2 and status.touching == 0
    assert status.min_clearance < 0.0


def test_walking_past_an_obstacle_is_no_collision():
    with Simulation(make_scenario([cylinder(1.0, 0.4)]), NOISELESS) as simulation:
        half_width = robot_extent(simulation)[1][1]
        drive(simulation, (0.1, 0.0, 0.0), 15.0)
        assert simulation.collisions == 0
        assert simulation.min_clearance == pytest.approx(0.4 - 0.05 - half_width, abs=0.02)


def robot_extent(simulation):
    """Axis-aligned bounds (lower, upper) of the robot model as pybullet has it now."""
    world = simulation.world
    boxes = [pybullet.getAABB(world.robot_id, link, physicsClientId=world.client)
             for link in range(-1, pybullet.getNumJoints(world.robot_id, physicsClientId=world.client))]
    return np.min([lower for lower, _ in boxes], axis=0), np.max([upper for _, upper in boxes], axis=0)


def test_laser_follows_the_walking_robot():
    scenario = load_scenario('paper_two_obstacles')
    cylinder_x = next(o.x for o in scenario.obstacles if o.shape == 'cylinder')
    with Simulation(scenario, NOISELESS) as simulation:
        before = simulation.scan()[333]
        drive(simulation, (0.1, 0.0, 0.0), 2.0)
        after = simulation.scan()[333]
    assert before == pytest.approx(cylinder_x - 0.05, abs=2e-3)
    assert before - after == pytest.approx(0.2, abs=1e-3)


def test_runs_are_deterministic_given_the_seed():
    scenario = load_scenario('paper_two_obstacles')

    def run(seed):
        with Simulation(scenario, SimConfig(seed=seed)) as simulation:
            scans = drive(simulation, (0.1, 0.02, 0.1), 3.0)
            return simulation.ground_truth(), np.array([scan for _, scan in scans])
    truth_a, scans_a = run(1)
    truth_b, scans_b = run(1)
    truth_c, _ = run(2)
    assert truth_a == truth_b and truth_a != truth_c
    np.testing.assert_array_equal(scans_a, scans_b)


def test_reset_returns_to_the_start_and_keeps_the_clock():
    scenario = make_scenario([cylinder(0.6, 0.0)])
    with Simulation(scenario, SimConfig(seed=4)) as simulation:
        first = drive(simulation, (0.1, 0.0, 0.0), 6.0)
        first_truth = simulation.ground_truth()
        simulation.reset()
        assert simulation.sim_time == pytest.approx(6.0)
        assert (simulation.collisions, simulation.odometry().x) == (0, 0.0)
        assert simulation.ground_truth()[:3] == pytest.approx((0.0, 0.0, 0.0))
        second = drive(simulation, (0.1, 0.0, 0.0), 6.0)
        assert simulation.ground_truth() == first_truth
    np.testing.assert_array_equal(first[-1][1], second[-1][1])


@pytest.mark.parametrize('kwargs, field', [
    ({'control_rate_hz': 45.0}, 'control_rate_hz'),
    ({'control_rate_hz': 0.0}, 'control_rate_hz'),
    ({'model': 'mesh'}, 'model'),
    ({'motion_noise_q': -1.0}, 'motion_noise_q'),
    ({'seed': -3}, 'seed'),
])
def test_bad_configs_are_rejected_by_name(kwargs, field):
    with pytest.raises(ValueError, match=field):
        SimConfig(**kwargs)


def test_commands_must_be_finite():
    with Simulation(make_scenario()) as simulation, pytest.raises(ValueError, match='wz'):
        simulation.set_command(0.1, 0.0, float('nan'))


@pytest.mark.skipif(importlib.util.find_spec('qibullet') is not None, reason='qibullet is installed')
def test_qibullet_model_without_qibullet_says_how_to_enable_it():
    with pytest.raises(RuntimeError, match='pip install qibullet'):
        Simulation(make_scenario(), SimConfig(model='qibullet'))


def test_bench_reports_the_real_time_factor():
    result = bench_sim(runs=1, sim_seconds=0.5)
    assert set(result) >= {'real_time_factor', 'step_ms_median', 'scan_ms_median'}
    assert result['real_time_factor'] > 0.0


def test_path_and_landmark_drawing_is_harmless_headless():
    with Simulation(load_scenario('paper_two_obstacles')) as simulation:
        simulation.draw_path([(0.0, 0.0), (0.6, 0.3), (2.0, 0.0)])
        simulation.draw_path([(0.0, 0.0), (2.0, 0.0)])
        simulation.draw_landmarks([(0.6, 0.0), (1.2, -0.3)])
        assert simulation.step() is None
