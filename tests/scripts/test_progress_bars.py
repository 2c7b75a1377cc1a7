"""The long scripts show progress on a terminal and stay quiet when not on one (tqdm's disable=None)."""
import fcntl
import json
import os
import pty
import struct
import subprocess
import sys
import termios
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parents[2] / 'scripts'
FPI_NOISE = [sys.executable, str(SCRIPTS / 'fpi_noise.py'), '--seeds', '2']


def test_no_bar_when_stderr_is_not_a_terminal():
    result = subprocess.run(FPI_NOISE, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0
    assert result.stderr == ''
    assert json.loads(result.stdout)['seeds'] == 2


def test_a_bar_on_a_terminal_and_results_still_on_stdout():
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack('HHHH', 24, 100, 0, 0))
    process = subprocess.Popen(FPI_NOISE, stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    shown = b''
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:   # the terminal closed with the process
            break
        if not chunk:
            break
        shown += chunk
    stdout = process.stdout.read()
    assert process.wait(timeout=120) == 0
    os.close(master)
    assert b'fpi_noise: 100%' in shown and b'8/8' in shown
    assert json.loads(stdout)['seeds'] == 2


def test_every_long_script_uses_the_bar():
    for name in ('compare_learners.py', 'fpi_noise.py', 'bench.py', 'mission_bench.py'):
        assert 'from progress_bars import progress' in (SCRIPTS / name).read_text(), name
