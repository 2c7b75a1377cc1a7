"""Re-execute a script under the project's .venv when started with another Python.

Users call `python scripts/bringup.py` with whatever `python` is first on PATH;
everything the project needs lives in .venv (make setup), so the scripts switch
to it before importing anything from ROS.
"""
import os
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
VENV = REPO_ROOT / '.venv'


def ensure_venv():
    """Exec this script again with .venv/bin/python unless already running in .venv."""
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    venv_python = VENV / 'bin' / 'python'
    if not venv_python.exists():
        sys.exit(f'nao-foql: {VENV} does not exist; run `make setup` in {REPO_ROOT} first')
    env = dict(os.environ)
    # A bootstrapped parent venv's marker would make the .venv skip its own library set-up.
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    os.execve(str(venv_python), [str(venv_python), *sys.argv], env)
