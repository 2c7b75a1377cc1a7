"""The pid of a node process that bringup started for a run (found by the run's ROS_LOG_DIR)."""
from pathlib import Path


def pid_of_module(run_dir, module):
    marker = f'ROS_LOG_DIR={Path(run_dir) / "ros_log"}'.encode()
    found = []
    for entry in Path('/proc').iterdir():
        try:
            if entry.name.isdigit() and module.encode() in (entry / 'cmdline').read_bytes() \
                    and marker in (entry / 'environ').read_bytes().split(b'\0'):
                found.append(int(entry.name))
        except OSError:
            continue
    assert len(found) == 1, f'{module}: {found}'
    return found[0]
