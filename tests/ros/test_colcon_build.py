"""A user with ROS 2 Jazzy builds the workspace with colcon: check it builds and installs.

colcon comes from PyPI (colcon-common-extensions); the ROS packages it builds
against are the venv's wheels, so the build environment points CMake and the
ament index at the venv prefix as ../shared/PLATFORM.md describes.
"""
import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SRC = REPO / 'ros2_ws/src'
PYTHON_PACKAGES = ['nao_foql_sim', 'nao_fastslam', 'nao_foql_planner', 'nao_fpi_controller', 'nao_safety', 'nao_live_view']
VENV = Path(sys.prefix)


def console_scripts(package):
    """Entry-point names declared in a package's setup.py."""
    tree = ast.parse((SRC / package / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    return [ast.literal_eval(item).split('=')[0].strip() for item in value.elts]
    return []


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    base = tmp_path_factory.mktemp('colcon')
    env = dict(os.environ, AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=f'{VENV / "bin"}:{os.environ["PATH"]}', PYTHONWARNINGS='ignore')
    command = [
        str(VENV / 'bin/colcon'), '--log-base', str(base / 'log'), 'build',
        '--base-paths', str(SRC), '--build-base', str(base / 'build'), '--install-base', str(base / 'install'),
        '--event-handlers', 'console_direct-', '--cmake-args', f'-DPython3_EXECUTABLE={sys.executable}',
        '-DBUILD_TESTING=OFF']
    result = subprocess.run(command, cwd=base, env=env, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, f'colcon build failed:\n{result.stdout[-4000:]}\n{result.stderr[-4000:]}'
    return base / 'install'


@pytest.mark.slow
@pytest.mark.parametrize('package', PYTHON_PACKAGES + ['nao_foql_msgs'])
def test_package_installs_with_ament_index_entry(colcon_install, package):
    assert (colcon_install / package / 'share' / package / 'package.xml').is_file()
    assert (colcon_install / package / 'share/ament_index/resource_index/packages' / package).is_file()


@pytest.mark.slow
@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_entry_points_are_installed_where_ros2_run_looks(colcon_install, package):
    for name in console_scripts(package):
        assert (colcon_install / package / 'lib' / package / name).is_file(), f'{package}: {name} not installed'


@pytest.mark.slow
def test_installed_interfaces_import_and_publish(colcon_install, tmp_path):
    """The colcon-installed messages work with PYTHONPATH + LD_LIBRARY_PATH (no RPATH in the libraries)."""
    prefix = colcon_install / 'nao_foql_msgs'
    site = next(prefix.glob('lib/python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=str(site), LD_LIBRARY_PATH=f'{prefix / "lib"}:{os.environ.get("LD_LIBRARY_PATH", "")}',
               ROS_LOG_DIR=str(tmp_path), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    script = (
        'import rclpy, nao_foql_msgs.msg as m\n'
        f'assert m.__file__.startswith({str(site)!r}), m.__file__\n'
        'rclpy.init(); n = rclpy.create_node("colcon_probe")\n'
        'n.create_publisher(m.ObstacleAlert, "alert", 1).publish(m.ObstacleAlert(d_ro=0.3))\n'
        'print("published")\n')
    result = subprocess.run([sys.executable, '-c', script], env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and 'published' in result.stdout, result.stderr
