"""Progress for the long scripts: a tqdm bar on a terminal, nothing when stderr is not one (a log, CI, a pipe).

tqdm's disable=None does exactly that: it checks whether the bar's stream
(stderr here, so stdout stays the scripts' results) is a TTY.
"""
import sys

from tqdm import tqdm


class _Bar(tqdm):
    """A bar that closes itself (its last line ended) when it reaches its total."""

    def update(self, n=1):
        shown = super().update(n)
        if self.total is not None and self.n >= self.total:
            self.close()
        return shown


def progress(iterable=None, **options):
    """tqdm(iterable, ...) on stderr, shown only on a terminal; same arguments as tqdm."""
    options.setdefault('disable', None)
    options.setdefault('file', sys.stderr)
    options.setdefault('dynamic_ncols', True)
    return _Bar(iterable, **options)


def say(line):
    """Print a line on stderr without breaking a bar that is showing."""
    tqdm.write(line, file=sys.stderr)
