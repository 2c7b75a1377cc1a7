"""The user-facing scripts: started with another Python, and topic_echo printing a latched topic."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

SCRIPTS = Path(__file__).resolve().parents[2] / 'scripts'
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def base_python():
    """The interpreter the venv was made from: a Python without the project's packages."""
    for name in ('python3', 'python'):
        candidate = Path(sys.base_prefix) / 'bin' / name
        if candidate.exists():
            return str(candidate)
    raise FileNotFoundError(f'no python under {sys.base_prefix}/bin')


def test_bringup_reexecutes_itself_under_the_venv(tmp_path):
    env = {key: value for key, value in os.environ.items()
           if key not in ('VIRTUAL_ENV', 'PYTHONPATH', '_ROS_WHEELS_BOOTSTRAP_COMPLETE')}
    env['ROS_LOG_DIR'] = str(tmp_path)
    probe = subprocess.run([base_python(), '-c', 'import rclpy'], capture_output=True, env=env)
    assert probe.returncode != 0, 'the base Python must not have rclpy, or this test proves nothing'
    result = subprocess.run([base_python(), str(SCRIPTS / 'bringup.py'), '--help'],
                            capture_output=True, text=True, timeout=120, env=env)
    assert result.returncode == 0, result.stderr
    assert '--until-goal' in result.stdout and '--robot' in result.stdout


def test_bringup_rejects_a_broken_scenario_naming_the_field(tmp_path):
    broken = tmp_path / 'broken.yaml'
    broken.write_text('name: broken\nstart: {x: 0.0, y: 0.0}\ngoal: {x: 2.0, y: 0.0}\nobstacles: []\n'
                      'landmarks: []\nmotion_noise_q: -1\n')
    result = subprocess.run([sys.executable, str(SCRIPTS / 'bringup.py'), '--scenario', str(broken),
                             '--run-dir', str(tmp_path / 'run')], capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert 'motion_noise_q' in result.stderr and str(broken) in result.stderr


def test_topic_echo_prints_the_latched_path_as_yaml(ros_graph):
    publisher = ros_graph.node.create_publisher(PathMsg, '/foql/path', LATCHED)
    path = PathMsg()
    path.header.frame_id = 'map'
    for x in (0.2, 0.3):
        pose = PoseStamped()
        pose.header.frame_id = 'map'
        pose.pose.position.x = x
        path.poses.append(pose)
    publisher.publish(path)  # before topic_echo starts: it must still get it
    echo = ros_graph.start('topic_echo', ['python', str(SCRIPTS / 'topic_echo.py'), '/foql/path', '--count', '1',
                                          '--domain-id', str(ros_graph.domain_id)])
    echo.may_exit = True
    assert ros_graph.wait_for_exit(echo, 60.0) == 0, echo.log_tail()
    printed = yaml.safe_load(echo.log_tail(200).split('---')[0])
    assert printed['header']['frame_id'] == 'map'
    assert [p['pose']['position']['x'] for p in printed['poses']] == [0.2, 0.3]


def test_bringup_offers_every_planner_the_node_accepts():
    """bringup spells the planner names out (it starts without numba); they must be the planner node's."""
    import ast
    from nao_foql_planner.planning import PLANNERS
    tree = ast.parse((SCRIPTS / 'bringup.py').read_text())
    offered = next(ast.literal_eval(node.value) for node in tree.body if isinstance(node, ast.Assign)
                   and any(getattr(target, 'id', None) == 'ALGORITHMS' for target in node.targets))
    assert offered == PLANNERS


def test_mission_bench_jobs_run_missions_at_once_in_domains_of_their_own(monkeypatch):
    """With --jobs the same missions run, their runs come back in the same order, no two missions that
    overlap in time share a ROS domain, and each mission's domain is claimed with the tests' lock (a bench
    beside the tests took unlocked domains, and a test's GoalStatus ended one of its missions)."""
    import fcntl
    import threading
    import mission_bench
    from ros_domains import LOCK_DIR
    active, lock, overlaps, unlocked = {}, threading.Lock(), [], []

    def fake_run(scenario, algorithm, seed, factor, work_dir, domain_id, variant):
        with open(LOCK_DIR / f'{domain_id}.lock', 'w') as other:   # another process's claim of the domain
            try:
                fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
                unlocked.append(domain_id)
            except BlockingIOError:
                pass
        with lock:
            overlaps.append(domain_id in active.values())
            active[threading.get_ident()] = domain_id
        threading.Event().wait(0.01 * (seed % 3))  # missions of different lengths
        with lock:
            del active[threading.get_ident()]
        return {'exit_code': 0, 'reached_goal': True, 'collisions': 0, 'min_clearance_m': 0.3 + seed / 100,
                'time_to_goal_s': 30.0 + seed, 'alert_to_path_ms': [float(seed)], 'map_update_ms_p99': 1.0,
                'last_line': f'{algorithm} {seed}'}

    monkeypatch.setattr(mission_bench, 'run_mission', fake_run)
    logs = []
    for jobs in (1, 3):
        log = __import__('io').StringIO()
        figures = mission_bench.bench_mission(seeds=4, algorithms=('foql', 'astar'), scenarios=['paper_two_obstacles'],
                                              factors=(0.0,), log=log, jobs=jobs)
        logs.append((log.getvalue().splitlines(), json.dumps(figures, sort_keys=True)))  # NaN-safe
    assert logs[0] == logs[1] and not any(overlaps) and not unlocked
    assert json.loads(logs[0][1])['astar.alert_to_path_ms_p99'] == pytest.approx(2.97)


def test_mission_bench_ratios_are_against_the_scenario_limit_and_variants_get_their_own_keys(monkeypatch, tmp_path):
    import mission_bench
    calls = []

    def fake_run(scenario, algorithm, seed, factor, work_dir, domain_id, variant):
        calls.append(variant)
        seconds = {'smoothed': 20.0, 'raw': 30.0}[variant] + seed
        return {'exit_code': 0 if seed < 2 else 4, 'reached_goal': seed < 2, 'collisions': seed // 2,
                'collisions_hit_standing': seed, 'min_clearance_m': 0.3, 'min_clearance_moving_m': 0.2 - seed / 10,
                'slam_rmse_m': 0.01 * (seed + 1), 'time_to_goal_s': seconds, 'walked_length_m': 2.5 + seed,
                'alert_to_path_ms': [], 'map_update_ms_p99': 1.0, 'last_line': ''}

    monkeypatch.setattr(mission_bench, 'run_mission', fake_run)
    monkeypatch.setattr(mission_bench, 'time_limit_s', lambda scenario: (2.0, 12.5))
    log = __import__('io').StringIO()
    figures = mission_bench.bench_mission(seeds=3, algorithms=('foql',), scenarios=['paper_two_obstacles'],
                                          factors=(0.0,), variants=('smoothed', 'raw'), log=log)
    assert sorted(calls) == ['raw'] * 3 + ['smoothed'] * 3
    assert figures['paper_two_obstacles.limit_s'] == 12.5 and figures['paper_two_obstacles.shortest_safe_m'] == 2.0
    # Seeds 0 and 1 reached the goal (seed 2 failed: not in the ratios): 20 and 21 s over 12.5 s.
    assert figures['paper_two_obstacles.rtf0.time_to_goal_ratio'] == pytest.approx(20.5 / 12.5)
    assert figures['paper_two_obstacles.rtf0.time_to_goal_ratio_max'] == pytest.approx(21 / 12.5)
    assert figures['paper_two_obstacles.rtf0.path_length_ratio'] == pytest.approx(3.0 / 2.0)
    assert figures['paper_two_obstacles.rtf0.raw.time_to_goal_ratio'] == pytest.approx(30.5 / 12.5)
    assert figures['paper_two_obstacles.rtf0.raw.expected_rate'] == pytest.approx(2 / 3)
    # issue 12's figures: robot collisions and the runs they happened in, hits on a standing robot apart, the
    # clearance to moving obstacles while walking, the SLAM error
    assert (figures['paper_two_obstacles.rtf0.collisions'], figures['paper_two_obstacles.rtf0.runs_with_collisions'],
            figures['paper_two_obstacles.rtf0.collisions_hit_standing']) == (1, 1, 3)
    assert figures['paper_two_obstacles.rtf0.min_clearance_moving_m'] == pytest.approx(0.0)
    assert figures['paper_two_obstacles.rtf0.slam_rmse_m'] == pytest.approx(0.02)
    # The recorded runs give the same figures again (--from-runs).
    runs_file = tmp_path / 'runs.jsonl'
    runs_file.write_text(log.getvalue())
    assert json.dumps(mission_bench.summarise_file(runs_file), sort_keys=True) == json.dumps(figures, sort_keys=True)


def test_the_mission_benchs_frozen_variant_stands_every_moving_obstacle_where_it_starts(tmp_path):
    from nao_foql_sim.scenario import load_scenario
    import mission_bench
    frozen = load_scenario(mission_bench.frozen_scenario('patrol', tmp_path))
    moving = load_scenario('patrol')
    assert not any(o.moving for o in frozen.obstacles) and all(o.moving for o in moving.obstacles)
    assert sorted((round(o.x, 6), round(o.y, 6)) for o in frozen.obstacles) == [(1.2, -1.3), (2.4, 1.3)]
    assert (frozen.start, frozen.goal, frozen.landmarks) == (moving.start, moving.goal, moving.landmarks)


def test_the_dynamic_section_runs_every_moving_room_and_its_frozen_reference(monkeypatch):
    import mission_bench
    calls = []

    def fake_run(scenario, algorithm, seed, factor, work_dir, domain_id, variant):
        calls.append((scenario, algorithm, factor, variant))
        return {'exit_code': 0, 'reached_goal': True, 'collisions': 0, 'collisions_hit_standing': 0,
                'min_clearance_m': 0.3, 'min_clearance_moving_m': 0.4, 'time_to_goal_s': 20.0 + seed,
                'alert_to_path_ms': [1.0], 'map_update_ms_p99': 1.0, 'last_line': ''}

    monkeypatch.setattr(mission_bench, 'run_mission', fake_run)
    figures = mission_bench.bench_dynamic(seeds=3, frozen_seeds=1, jobs=1)
    rooms = {'person_crossing', 'oncoming', 'patrol', 'paper_with_walker'}
    assert set(mission_bench.moving_scenarios()) == rooms
    expected = [(room, 'foql', 0.0, variant) for room in rooms for variant in ['smoothed'] * 3 + ['frozen']]
    assert sorted(calls) == sorted(expected)
    for room in rooms:
        assert figures[f'{room}.rtf0.runs'] == 3 and figures[f'{room}.rtf0.frozen.runs'] == 1
        assert figures[f'{room}.rtf0.frozen.time_to_goal_s'] == 20.0
    assert figures['runs'] == 12      # the totals are the moving runs'


def test_bringup_gives_its_nodes_the_discovery_profile_unless_the_user_has_one(tmp_path):
    """The profile parses (Fast DDS reports a profile it cannot read on stderr and goes on without it), and a
    user's own profile, in either variable, is left alone."""
    import os
    import subprocess
    import sys
    import bringup
    assert bringup.discovery_profile({}) == {'FASTRTPS_DEFAULT_PROFILES_FILE': str(bringup.DISCOVERY_PROFILE)}
    assert bringup.discovery_profile({'FASTRTPS_DEFAULT_PROFILES_FILE': '/mine.xml'}) == {}
    assert bringup.discovery_profile({'FASTDDS_DEFAULT_PROFILES_FILE': '/mine.xml'}) == {}
    from ros_domains import claim_domain_id
    domain_id, lock = claim_domain_id()
    with lock:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                   ROS_LOG_DIR=str(tmp_path), **bringup.discovery_profile({}))
        node = subprocess.run([sys.executable, '-c', 'import rclpy; rclpy.init(); rclpy.create_node("probe"); '
                               'rclpy.shutdown(); print("created")'], env=env, capture_output=True, text=True,
                              timeout=60)
    assert node.stdout.strip() == 'created' and 'XMLPARSER' not in node.stderr, node.stderr
