"""Child processes that cannot outlive their parent.

Nodes run in their own process group (so a terminal's Ctrl-C reaches only the
parent, which then stops the robot before anything else). The price is that a
parent killed outright would leave them running; Linux's PR_SET_PDEATHSIG makes
the kernel send each child SIGTERM when its parent dies, however it dies.
"""
import ctypes
import os
import signal

PR_SET_PDEATHSIG = 1
_libc = ctypes.CDLL(None, use_errno=True)


def die_with_parent():
    """preexec_fn for subprocess.Popen: SIGTERM this child when the parent exits."""
    if _libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), 'prctl(PR_SET_PDEATHSIG) failed')
    os.setsid()
