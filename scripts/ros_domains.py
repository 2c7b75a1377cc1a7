"""ROS domain ids claimed with a lock file, so that graphs started on one machine at once (the tests, the
mission bench's parallel missions, the live-view bench) never share a domain. The network bench runs its
hosts in network namespaces of their own, on a fixed domain.

A mission bench run beside the tests took domains 60-89 without the tests' locks: one of its paper missions
ended "goal unreachable: test", a GoalStatus published by a monitor test in the same domain.
"""
import fcntl
import itertools
import os
import tempfile
from pathlib import Path

DOMAIN_IDS = range(1, 101)
LOCK_DIR = Path(tempfile.gettempdir()) / 'nao_foql_domains'

_claims = itertools.count()


def claim_domain_id():
    """Return (domain_id, lock_file) for a domain id no other process on this machine holds; the claim lasts
    until lock_file is closed (or the process ends).

    Each claim of a process starts one domain further on: the tests of one pytest process claimed the same
    domain one after another, and a node of the previous test still in the graph's discovery data (the rogue
    /scan publishers of the fastslam_node tests) showed up in the next one's publisher counts."""
    LOCK_DIR.mkdir(exist_ok=True)
    start = (os.getpid() + next(_claims)) % len(DOMAIN_IDS)
    for offset in range(len(DOMAIN_IDS)):
        domain_id = DOMAIN_IDS[(start + offset) % len(DOMAIN_IDS)]
        lock_file = open(LOCK_DIR / f'{domain_id}.lock', 'w')
        try:
            fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock_file.close()
            continue
        return domain_id, lock_file
    raise RuntimeError(f'all ROS domain ids {DOMAIN_IDS.start}-{DOMAIN_IDS.stop - 1} are in use on this machine')
