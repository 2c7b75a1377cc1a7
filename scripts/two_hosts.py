"""Two "hosts" on one machine: two network namespaces joined by a veth pair, for a graph split across a link.

Each namespace has its own loopback and one end of the veth with an address of
the 10.213.<k>.0/24 subnet (k from the process id, so two runs at once do not
clash), and a multicast route on the veth (there is no default route) so that
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET discovery finds the other side. Nothing
outside the two namespaces is touched; `close()` (or leaving the `with` block,
also after a failure) deletes them, which deletes the veth too.

The link can be made worse: `limit_rate('5mbit')` puts a token bucket (tbf)
on both ends, `drop_randomly(percent)` an nftables `numgen random` drop rule
on both ends (needs the `nft` command). This kernel has no netem: delay and
jitter cannot be emulated.

    with TwoHosts() as hosts:
        robot = hosts.popen('a', [sys.executable, 'scripts/bringup.py', '--role', 'robot', ...])
        hosts.link_bytes()  # {'a': (rx, tx), 'b': (rx, tx)}
"""
import os
import shutil
import subprocess

SIDES = ('a', 'b')


def unavailable_reason() -> str | None:
    """Why namespaces cannot be made here (one line), or None."""
    if os.geteuid() != 0:
        return 'network namespaces need root'
    if shutil.which('ip') is None:
        return 'no `ip` command (iproute2)'
    probe = f'nfqprobe{os.getpid()}'
    made = subprocess.run(['ip', 'netns', 'add', probe], capture_output=True, text=True)
    if made.returncode != 0:
        return f'`ip netns add` failed: {made.stderr.strip()}'
    subprocess.run(['ip', 'netns', 'del', probe], capture_output=True)
    return None


def drop_unavailable_reason() -> str | None:
    """Why random loss cannot be emulated (one line), or None."""
    return None if shutil.which('nft') else 'no `nft` command (Debian package nftables): no random loss'


class TwoHosts:
    """Namespaces `<name>a` and `<name>b` joined by veth `<name>a` / `<name>b` (module docstring)."""

    def __init__(self, name: str | None = None):
        token = os.getpid() % 250
        self.name = name or f'nfq{os.getpid()}'
        self.namespaces = {side: f'{self.name}{side}' for side in SIDES}
        self.devices = {side: f'v{self.name}{side}'[:15] for side in SIDES}
        self.addresses = {'a': f'10.213.{token}.1', 'b': f'10.213.{token}.2'}
        self._made = []
        try:
            self._make()
        except BaseException:
            self.close()
            raise

    def _ip(self, *argv, side=None):
        command = ['ip'] + (['-n', self.namespaces[side]] if side else []) + list(argv)
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f'{" ".join(command)}: {result.stderr.strip()}')

    def _make(self):
        for side in SIDES:
            self._ip('netns', 'add', self.namespaces[side])
            self._made.append(self.namespaces[side])
        self._ip('link', 'add', self.devices['a'], 'netns', self.namespaces['a'], 'type', 'veth', 'peer', 'name',
                 self.devices['b'], 'netns', self.namespaces['b'])
        for side in SIDES:
            self._ip('addr', 'add', f'{self.addresses[side]}/24', 'dev', self.devices[side], side=side)
            self._ip('link', 'set', 'lo', 'up', side=side)
            self._ip('link', 'set', self.devices[side], 'up', side=side)
            self._ip('route', 'add', '224.0.0.0/4', 'dev', self.devices[side], side=side)

    def command(self, side: str, argv: list[str]) -> list[str]:
        """argv run inside the namespace of `side`."""
        return ['ip', 'netns', 'exec', self.namespaces[side]] + list(argv)

    def popen(self, side: str, argv: list[str], **kwargs) -> subprocess.Popen:
        return subprocess.Popen(self.command(side, argv), **kwargs)

    def link_bytes(self) -> dict:
        """{side: (rx_bytes, tx_bytes)} of each veth end, from the kernel's counters."""
        counters = {}
        for side in SIDES:
            values = []
            for counter in ('rx_bytes', 'tx_bytes'):
                result = subprocess.run(self.command(side, ['cat', f'/sys/class/net/{self.devices[side]}/statistics/'
                                                                   f'{counter}']), capture_output=True, text=True,
                                        check=True)
                values.append(int(result.stdout))
            counters[side] = tuple(values)
        return counters

    def limit_rate(self, rate: str, burst: str = '64kbit', latency: str = '200ms'):
        """A token-bucket rate limit (tbf) on both ends, e.g. rate '5mbit'; replaces an earlier one."""
        for side in SIDES:
            self._ip_tc(side, 'qdisc', 'replace', 'dev', self.devices[side], 'root', 'tbf', 'rate', rate, 'burst',
                        burst, 'latency', latency)

    def drop_randomly(self, percent: int):
        """Drop `percent` % of the packets arriving at each end at random (nftables numgen, netdev ingress)."""
        for side in SIDES:
            script = (f'table netdev nfqloss {{\n  chain ingress {{\n    type filter hook ingress device '
                      f'"{self.devices[side]}" priority 0;\n    numgen random mod 100 < {int(percent)} drop\n  }}\n}}\n')
            result = subprocess.run(self.command(side, ['nft', '-f', '-']), input=script, capture_output=True,
                                    text=True)
            if result.returncode != 0:
                raise RuntimeError(f'nft on {side}: {result.stderr.strip()}')

    def set_link(self, up: bool):
        """Cut (up=False) or restore the link: the veth end of side a goes down or up."""
        self._ip('link', 'set', self.devices['a'], 'up' if up else 'down', side='a')

    def _ip_tc(self, side, *argv):
        result = subprocess.run(self.command(side, ['tc', *argv]), capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f'tc {" ".join(argv)} on {side}: {result.stderr.strip()}')

    def close(self):
        for namespace in reversed(self._made):
            subprocess.run(['ip', 'netns', 'del', namespace], capture_output=True)
        self._made = []

    def __enter__(self):
        return self

    def __exit__(self, *_exc):
        self.close()
