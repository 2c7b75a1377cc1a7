"""Moving obstacles in the Simulation: kinematic bodies on sim time, seen by the laser, collisions by kind."""
import math

import numpy as np
import pybullet
import pytest

from nao_foql_sim.collisions import (HIT_STANDING, ROBOT_MOVING, STANDING_SPEED_M_S, STANDING_TURN_RAD_S,
                                     collision_kind)
from nao_foql_sim.laser import LaserSpec
from nao_foql_sim.simulation import SimConfig, Simulation
from sim_scenarios import box, cylinder, make_scenario, moving_box, pole, walker

NOISELESS = SimConfig(motion_noise_q=0.0, laser=LaserSpec(range_noise_std=0.0))
SIM_START = SimConfig(motion_noise_q=0.0, laser=LaserSpec(range_noise_std=0.0), obstacle_clock='sim_start')


def drive(simulation, command, seconds):
    for index in range(round(seconds / simulation.dt)):
        if index % 5 == 0:
            simulation.set_command(*command)
        simulation.step()


def body_xy(simulation, body):
    position, _ = pybullet.getBasePositionAndOrientation(body, physicsClientId=simulation.world.client)
    return np.array(position)


def test_moving_bodies_follow_their_motion_in_sim_time_and_are_never_pushed():
    person = walker([(1.0, -1.0), (1.0, 1.0)], speed=0.5, mode='pingpong', start_delay=0.4)
    crate = moving_box([(2.0, 1.0), (3.0, 1.0), (3.0, 2.0)], yaw=0.3, speed=1.0, mode='loop')
    scenario = make_scenario([cylinder(0.6, 0.8), person, crate], goal=(2.5, 0.0))
    with Simulation(scenario, SIM_START) as simulation:
        (person_id, _), (crate_id, _) = simulation.world.moving
        for _ in range(300):   # 6 s: the walker's pingpong turns at y = 1 and the crate's loop closes
            simulation.set_command(0.0, 0.0, 0.0)
            simulation.step()
            t = simulation.sim_time
            for body, obstacle in ((person_id, person), (crate_id, crate)):
                np.testing.assert_allclose(body_xy(simulation, body),
                                           [*obstacle.motion.position(t), obstacle.height / 2], atol=1e-9)
        _, orientation = pybullet.getBasePositionAndOrientation(crate_id, physicsClientId=simulation.world.client)
        assert orientation[2:] == pytest.approx((math.sin(0.15), math.cos(0.15)))   # translates, keeps its yaw
        states = simulation.moving_obstacles()
        assert [s.index for s in states] == [1, 2]
        assert (states[0].x, states[0].y) == pytest.approx(tuple(person.motion.position(6.0)))
        assert (states[0].vx, states[0].vy) == pytest.approx(tuple(person.motion.velocity(6.0)))


def test_the_laser_sees_a_moving_body_where_it_is():
    person = walker([(1.5, -1.5), (1.5, 1.5)], speed=0.5, mode='pingpong', start_delay=1.0)
    scenario = make_scenario([person], goal=(3.0, 0.0))
    with Simulation(scenario, SIM_START) as simulation:
        angles = simulation.config.laser.beam_angles()
        seen = []
        for _ in range(250):   # 5 s, a scan every 0.1 s
            scan = simulation.step()
            if scan is None:
                continue
            t = simulation.sim_time
            origin = simulation.scan_origin()
            expected = scenario.ray_ranges(origin[:2], angles, simulation.config.laser.range_max, t=t)
            hit = np.isfinite(expected) & np.isfinite(scan)
            # Bullet's cylinder is a polygon-like hull: exact in the middle, up to ~2 cm off at grazing beams
            errors = np.abs(scan[hit] - expected[hit])
            assert hit.sum() >= 20 and np.median(errors) < 2e-3 and errors.max() < 0.03, (t, errors)
            assert abs(int(np.isfinite(scan).sum()) - int(np.isfinite(expected).sum())) <= 2   # grazing beams
            seen.append((t, float(np.min(scan)), float(angles[np.argmin(scan)])))
    # waiting at (1.5, -1.5) until 1 s, then crossing ahead of the robot: at t = 4 it is at (1.5, 0)
    at_4 = next(s for s in seen if s[0] == pytest.approx(4.0))
    laser_x = simulation.laser_offset[0]
    assert at_4[1] == pytest.approx(1.5 - laser_x - 0.25, abs=3e-3)
    assert at_4[2] == pytest.approx(0.0, abs=math.radians(0.5))
    assert seen[0][2] == pytest.approx(math.atan2(-1.5, 1.5 - laser_x), abs=math.radians(5))


@pytest.mark.parametrize('approach, sideways, turn, obstacle, kind', [
    (STANDING_SPEED_M_S, 0.0, 0.0, (0.3, 0.0), HIT_STANDING),
    (STANDING_SPEED_M_S * (1 + 1e-6), 0.0, 0.0, (0.3, 0.0), ROBOT_MOVING),
    (-0.1, 0.0, 0.0, (-0.3, 0.0), HIT_STANDING),   # backing away from a person who walks faster into it
    (0.0, 0.16, 0.0, (0.0, 0.3), HIT_STANDING),    # walking past across the contact: the body came at it
    (0.0, 0.0, STANDING_TURN_RAD_S, (0.0, -0.3), HIT_STANDING),
    (0.0, 0.0, -STANDING_TURN_RAD_S * (1 + 1e-6), (0.0, -0.3), ROBOT_MOVING),  # a turn sweeps the arms
    (-0.1, 0.0, 0.0, (0.0, 0.0), ROBOT_MOVING),    # a moving obstacle waiting (start_delay) is static
    (-0.1, 0.0, 0.0, None, ROBOT_MOVING),          # a static obstacle
    (0.16, 0.0, 0.0, (-0.3, 0.0), ROBOT_MOVING),   # both moving toward each other
])
def test_collision_kind_at_its_thresholds(approach, sideways, turn, obstacle, kind):
    """approach: the robot's speed toward the contact, sideways: across it; any contact direction."""
    toward = (0.0, 1.0)     # base_link unit vector from the robot to the contact: on its left (exact arithmetic)
    velocity = (approach * toward[0] - sideways * toward[1], approach * toward[1] + sideways * toward[0], turn)
    assert collision_kind(velocity, obstacle, toward) == kind


def test_a_robot_backing_away_from_a_faster_walker_is_hit_not_hitting():
    """The oncoming scenario's case: the robot gives way at 0.1 m/s, the person comes on at 0.3 m/s."""
    person = walker([(1.2, 0.0), (-1.0, 0.0)], speed=0.3, mode='pingpong', start_delay=0.0)
    with Simulation(make_scenario([person], goal=(2.0, 0.0)), SIM_START) as simulation:
        drive(simulation, (-0.1, 0.0, 0.0), 5.0)
        status = simulation.status()
    assert (status.collisions, status.collisions_hit_standing) == (0, 1)


def test_a_walker_into_the_standing_robot_is_hit_standing():
    person = walker([(0.0, -1.5), (0.0, 1.5)], speed=0.5, mode='pingpong', start_delay=0.0)
    with Simulation(make_scenario([person], goal=(2.0, 0.0)), SIM_START) as simulation:
        drive(simulation, (0.0, 0.0, 0.0), 4.0)
        status = simulation.status()
    assert (status.collisions, status.collisions_hit_standing) == (0, 1)
    assert status.min_clearance < 0.0
    # the default clock: one short step starts it, the watchdog stops the robot, the person walks into it
    person = walker([(0.05, -1.5), (0.05, 1.5)], speed=0.5, mode='pingpong', start_delay=1.0)
    with Simulation(make_scenario([person], goal=(2.0, 0.0)), NOISELESS) as simulation:
        simulation.set_command(0.05, 0.0, 0.0)
        for _ in range(250):
            simulation.step()
        status = simulation.status()
    assert status.obstacle_clock_start == 0.0
    assert (status.collisions, status.collisions_hit_standing) == (0, 1)


def test_the_obstacles_clock_starts_at_the_robots_first_step_and_a_reset_rearms_it():
    person = walker([(1.0, -1.0), (1.0, 1.0)], speed=0.5, mode='pingpong', start_delay=0.5)
    with Simulation(make_scenario([person], goal=(2.0, 0.0)), NOISELESS) as simulation:
        (body, _), = simulation.world.moving
        drive(simulation, (0.0, 0.0, 0.0), 3.0)     # commands of zero do not start it
        assert math.isnan(simulation.status().obstacle_clock_start) and simulation.obstacle_time == 0.0
        np.testing.assert_allclose(body_xy(simulation, body)[:2], [1.0, -1.0])
        simulation.set_command(0.1, 0.0, 0.0)
        simulation.step()                            # the first walking step: 3.00 -> 3.02 s
        assert simulation.status().obstacle_clock_start == pytest.approx(3.0)
        assert simulation.obstacle_time == pytest.approx(0.02)
        drive(simulation, (0.1, 0.0, 0.0), 1.48)     # to sim time 4.5: 1.5 s on the obstacles' clock
        assert simulation.obstacle_time == pytest.approx(1.5)
        np.testing.assert_allclose(body_xy(simulation, body)[:2], [1.0, -0.5], atol=1e-9)
        state, = simulation.moving_obstacles()
        assert (state.x, state.y, state.vx, state.vy) == pytest.approx((1.0, -0.5, 0.0, 0.5))
        simulation.reset()
        assert math.isnan(simulation.status().obstacle_clock_start)
        np.testing.assert_allclose(body_xy(simulation, body)[:2], [1.0, -1.0])
        drive(simulation, (0.1, 0.0, 0.0), 1.5)
        assert simulation.status().obstacle_clock_start == pytest.approx(4.5)
        np.testing.assert_allclose(body_xy(simulation, body)[:2], [1.0, -0.5], atol=1e-9)
    with pytest.raises(ValueError, match='obstacle_clock'):
        SimConfig(obstacle_clock='wall')


def test_the_robot_walking_into_a_walker_counts_against_it():
    # the walker waits (start_delay) on the course: the robot walks into a body that is not moving
    waiting = walker([(0.8, 0.0), (0.8, 2.0)], speed=0.3, start_delay=100.0)
    with Simulation(make_scenario([waiting], goal=(2.0, 0.0)), NOISELESS) as simulation:
        drive(simulation, (0.16, 0.0, 0.0), 4.0)
        status = simulation.status()
    assert (status.collisions, status.collisions_hit_standing) == (1, 0)
    # both moving: the walker crosses the course as the robot walks into its way
    person = walker([(0.8, -1.0), (0.8, 1.0)], speed=0.3, start_delay=0.0)
    with Simulation(make_scenario([person], goal=(2.0, 0.0)), NOISELESS) as simulation:
        drive(simulation, (0.16, 0.0, 0.0), 4.0)
        status = simulation.status()
        events = simulation.collision_monitor.events
        contacts = simulation.contacts
        simulation.reset()
        assert simulation.contacts == []
    assert (status.collisions, status.collisions_hit_standing) == (1, 0)
    assert [kind for _, kind in events] == [ROBOT_MOVING]
    # what the simulator node logs: when, with what, where the robot was
    assert [(contact.body, contact.kind) for contact in contacts] == [('obstacle 0 (moving cylinder)', ROBOT_MOVING)]
    assert 0.0 < contacts[0].sim_time < 4.0 and 0.0 < contacts[0].x < 0.8 and abs(contacts[0].y) < 0.05


def test_no_robot_node_reads_the_true_obstacle_poses():
    """/sim/obstacles is for viewers and evaluation, as /sim/ground_truth is (DESIGN.md): only the simulator
    package may name it."""
    from pathlib import Path
    src = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'src'
    readers = [path for path in src.rglob('*.py')
               if '/sim/obstacles' in path.read_text() and 'nao_foql_sim' not in path.parts]
    assert readers == []


def test_a_laser_inside_a_body_reads_too_close_on_every_beam_and_is_clear_again_once_out():
    """Bullet skips a shape that holds a ray's start, so a body passing through the standing robot's head
    read +inf (free) on every beam; a real laser covered by a body reads too close (REP 117: -inf)."""
    person = walker([(0.0, -1.5), (0.0, 1.5)], speed=0.5, mode='pingpong', start_delay=0.0)
    scenario = make_scenario([person], goal=(2.0, 0.0))
    with Simulation(scenario, SIM_START) as simulation:
        covered = []
        for _ in range(300):   # 6 s: the walker crosses the standing robot at t = 3 s
            scan = simulation.step()
            if scan is None:
                continue
            origin = simulation.scan_origin()
            inside = scenario.clearance(np.array(origin[:2]), t=simulation.obstacle_time)[0] < 0.0
            covered.append(inside)
            if inside:
                assert np.all(scan == -np.inf)
            else:
                assert not np.all(scan == -np.inf)   # just outside: the beams toward it are too close
    assert 3 <= sum(covered) < len(covered) - 10


def test_a_laser_above_a_low_body_it_stands_in_still_sees_over_it():
    low = make_scenario([box(0.0, 0.0, size=(0.6, 0.6, 0.2))], goal=(2.0, 0.0))
    with Simulation(low, NOISELESS) as simulation:
        assert np.all(simulation.scan() == np.inf)


@pytest.mark.parametrize('point, inside', [
    ((1.0 + 0.29 * math.cos(0.5), 0.29 * math.sin(0.5), 0.5), True),    # in the yawed box, along its long side
    ((1.0 - 0.29 * math.sin(0.5), 0.29 * math.cos(0.5), 0.5), False),   # as far out along its short side
    ((1.0, 0.0, 0.99), True), ((1.0, 0.0, 1.0), False),                 # its top
    ((-1.0, 1.0 + 0.039, 0.5), True), ((-1.0, 1.0 + 0.041, 0.5), False),  # the pole's surface
    ((2.0, 0.0, 0.5), False),
])
def test_what_a_point_is_inside(point, inside):
    scenario = make_scenario([box(1.0, 0.0, size=(0.6, 0.2, 1.0), yaw=0.5)], landmarks=[pole(-1.0, 1.0)])
    assert scenario.encloses(point) is inside
