"""The head laser: scan geometry, range and bearing of known obstacles, REP 117 values and noise."""
import numpy as np
import pytest

from nao_foql_sim.laser import LaserSpec
from nao_foql_sim.scenario import Pose2D
from nao_foql_sim.simulation import SimConfig, Simulation
from sim_scenarios import box, cylinder, make_scenario, pole

NOISELESS = SimConfig(laser=LaserSpec(range_noise_std=0.0))


def test_scan_geometry_is_the_papers_laser():
    spec = LaserSpec()
    assert spec.beam_count == 667
    assert spec.angle_increment == pytest.approx(np.radians(0.36))
    assert spec.angle_min == pytest.approx(-spec.angle_max)
    assert spec.angle_max - spec.angle_min == pytest.approx(np.radians(239.76))
    assert (spec.range_min, spec.range_max, spec.scan_period) == (0.02, 5.6, 0.1)
    angles = spec.beam_angles()
    assert len(angles) == 667 and angles[333] == pytest.approx(0.0)


@pytest.mark.parametrize('field, value', [('increment_deg', 0.0), ('range_max', 0.01), ('rate_hz', float('nan')),
                                          ('range_noise_std', -0.1), ('field_of_view_deg', 400.0)])
def test_bad_laser_specs_are_rejected_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        LaserSpec(**{field: value})


def nearest_return(simulation, ranges):
    finite = np.where(np.isfinite(ranges), ranges, np.inf)
    index = int(np.argmin(finite))
    return finite[index], simulation.config.laser.beam_angles()[index]


@pytest.mark.parametrize('start_yaw', [0.0, np.pi / 2])
def test_laser_sees_a_known_cylinder_at_the_right_range_and_bearing(start_yaw):
    scenario = make_scenario([cylinder(1.0, 0.5, radius=0.1)], start=Pose2D(0.0, 0.0, start_yaw))
    with Simulation(scenario, NOISELESS) as simulation:
        distance, bearing = nearest_return(simulation, simulation.scan())
    assert distance == pytest.approx(np.hypot(1.0, 0.5) - 0.1, abs=2e-3)
    assert bearing == pytest.approx(np.arctan2(0.5, 1.0) - start_yaw, abs=np.radians(0.36))


def test_every_beam_agrees_with_an_analytic_ray_cast():
    scenario = make_scenario([cylinder(0.8, 0.3, radius=0.08), box(1.5, -0.6, size=(0.3, 0.2, 1.0), yaw=0.4)],
                             landmarks=[pole(-1.0, 1.2)], start=Pose2D(0.1, -0.1, 0.3))
    with Simulation(scenario, NOISELESS) as simulation:
        ranges = simulation.scan()
        offset = simulation.laser_offset
    spec = NOISELESS.laser
    expected = scenario.ray_ranges((0.1 + np.cos(0.3) * offset[0], -0.1 + np.sin(0.3) * offset[0]),
                                   spec.beam_angles() + 0.3, spec.range_max)
    hit = np.isfinite(expected)
    assert hit.sum() > 20
    # Beams that graze an edge may go either way; all others must agree on hit or miss.
    mismatched = np.flatnonzero(np.isfinite(ranges) != hit)
    assert len(mismatched) <= 4
    both = hit & np.isfinite(ranges)
    # Bullet ray-casts a cylinder by GJK: up to about 1 mm off head-on, a few mm at grazing incidence.
    np.testing.assert_allclose(ranges[both], expected[both], atol=5e-3)
    assert np.median(np.abs(ranges[both] - expected[both])) < 5e-4


def test_empty_room_returns_no_hits_and_never_the_robot_itself():
    with Simulation(make_scenario(), NOISELESS) as simulation:
        simulation.set_command(0.1, 0.0, 0.3)
        scans = [scan for scan in (simulation.step() for _ in range(50)) if scan is not None]
    assert len(scans) == 10
    assert all(np.all(scan == np.inf) for scan in scans)


def test_obstacle_lower_than_the_laser_is_not_seen():
    scenario = make_scenario([cylinder(1.0, 0.0, radius=0.1, height=0.5)])
    with Simulation(scenario, NOISELESS) as simulation:
        assert np.all(simulation.scan() == np.inf)


def test_returns_closer_than_range_min_are_minus_inf():
    # A thin pole 15 mm in front of the laser (the head is kinematic, so it may intersect it).
    with Simulation(make_scenario(landmarks=[pole(0.02, 0.0, radius=0.005)]), NOISELESS) as simulation:
        ranges = simulation.scan()
    assert ranges[333] == -np.inf
    assert not np.any(np.isnan(ranges))


def test_range_noise_has_the_configured_spread_and_no_bias():
    scenario = make_scenario([box(2.0, 0.0, size=(0.1, 3.0, 1.0))])
    noise_std = 0.03
    with Simulation(scenario, SimConfig(laser=LaserSpec(range_noise_std=noise_std))) as simulation:
        scans = np.array([simulation.scan() for _ in range(40)])
    with Simulation(scenario, NOISELESS) as simulation:
        truth = simulation.scan()
    wall = np.isfinite(truth)
    errors = (scans[:, wall] - truth[wall]).ravel()
    assert errors.size > 5000
    assert errors.std() == pytest.approx(noise_std, rel=0.05)
    assert abs(errors.mean()) < 4 * noise_std / np.sqrt(errors.size)


def test_scans_are_deterministic_given_the_seed():
    scenario = make_scenario([box(2.0, 0.0, size=(0.1, 3.0, 1.0))])

    def scans(seed):
        with Simulation(scenario, SimConfig(seed=seed)) as simulation:
            return np.array([simulation.scan() for _ in range(3)])
    np.testing.assert_array_equal(scans(5), scans(5))
    assert not np.array_equal(scans(5), scans(6))
