"""Speed of one PI^alpha controller step (section `fpi` of scripts/bench.py)."""
import time

import numpy as np

from .controller import DEFAULT_MEMORY_LENGTH, FractionalPIController
from .limits import NAO_WALK_LIMITS


def bench_fpi(steps: int = 2000, repeats: int = 7, seed: int = 0) -> dict:
    """Return the median and 90th percentile time of one controller step at the default memory, in us."""
    rng = np.random.default_rng(seed)
    errors = rng.normal(scale=0.05, size=(steps, 3))
    feedforward = np.array([0.1, 0.0, 0.0])
    per_step = []
    for _ in range(repeats):
        controller = FractionalPIController(memory_length=DEFAULT_MEMORY_LENGTH,
                                            output_lower=NAO_WALK_LIMITS.lower,
                                            output_upper=NAO_WALK_LIMITS.upper)
        for error in errors[:DEFAULT_MEMORY_LENGTH]:
            controller.step(error, feedforward)
        times = np.empty(steps)
        for index, error in enumerate(errors):
            start = time.perf_counter()
            controller.step(error, feedforward)
            times[index] = time.perf_counter() - start
        per_step.append(times)
    samples = np.concatenate(per_step) * 1e6
    return {'step_us': float(np.median(samples)), 'step_us_p90': float(np.percentile(samples, 90)),
            'memory_length': DEFAULT_MEMORY_LENGTH}
