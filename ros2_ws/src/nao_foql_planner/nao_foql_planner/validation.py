"""Checks the package's configuration dataclasses share (one place for the rule and its message)."""
import math


def require_positive(config, names):
    """Raise ValueError naming the first of config's fields `names` that is not a finite number > 0 (a bool
    is not a number here: True would pass as 1)."""
    for name in names:
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value)
                                                                                 and value > 0.0):
            raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
