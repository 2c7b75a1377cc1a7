"""Grunwald-Letnikov fractional integral of order alpha with the short-memory principle.

The PI^alpha controller (paper Eq. 9, G(s) = kp + ki / s^alpha) needs the
integral of order alpha of the error, I^alpha e. Its Grunwald-Letnikov
discretisation at sample time h is

    I^alpha x(t_n) ~= h^alpha * sum_{j=0}^{n} w_j x(t_{n-j}),
    w_0 = 1,  w_j = w_{j-1} * (1 - (1 - alpha) / j)        (recursion)

(w_j = (-1)^j binom(-alpha, j); alpha = 1 gives w_j = 1, the rectangle rule).
The short-memory principle keeps only the newest L terms (j < L), so one step
costs O(L) and an error older than L samples is forgotten. Samples before the
first push are zero, as for a signal that starts at t = 0.
"""
import numpy as np

ALPHA_RANGE = (0.0, 2.0)


def check_alpha(alpha: float, name: str = 'alpha') -> float:
    """Return alpha as a float if it lies in the open interval (0, 2), else raise ValueError."""
    value = float(alpha)
    low, high = ALPHA_RANGE
    if not (np.isfinite(value) and low < value < high):
        raise ValueError(f'{name} must be a finite number in ({low:g}, {high:g}), got {alpha!r}')
    return value


def grunwald_letnikov_weights(alpha: float, length: int) -> np.ndarray:
    """Return the first `length` weights w_j of the integral of order alpha, by recursion."""
    alpha = check_alpha(alpha)
    if int(length) != length or length < 1:
        raise ValueError(f'length must be an integer >= 1, got {length!r}')
    length = int(length)
    factors = np.ones(length)
    j = np.arange(1, length)
    factors[1:] = 1.0 - (1.0 - alpha) / j
    return np.cumprod(factors)


class FractionalIntegrator:
    """Streaming short-memory I^alpha of several channels, each with its own order.

    Call `history_term()` for the part of the integral due to past samples, then
    `push(x)` to store the newest sample; the integral including x is
    `history_term() + step_gain * x`. The split lets a controller decide, after
    seeing the result, to store a different sample (anti-windup).
    """

    def __init__(self, alphas, sample_time: float, memory_length: int):
        alphas = np.atleast_1d(np.asarray(alphas, dtype=float))
        if alphas.ndim != 1 or alphas.size == 0:
            raise ValueError(f'alphas must be a non-empty 1-D sequence, got shape {alphas.shape}')
        for index, alpha in enumerate(alphas):
            check_alpha(alpha, f'alphas[{index}]')
        if not (np.isfinite(sample_time) and sample_time > 0.0):
            raise ValueError(f'sample_time must be a finite number > 0 s, got {sample_time!r}')
        if int(memory_length) != memory_length or memory_length < 1:
            raise ValueError(f'memory_length must be an integer >= 1 sample, got {memory_length!r}')
        self.alphas = alphas
        self.sample_time = float(sample_time)
        self.memory_length = int(memory_length)
        self.channels = alphas.size
        self.step_gain = self.sample_time ** alphas
        weights = np.stack([grunwald_letnikov_weights(a, self.memory_length) for a in alphas])
        # Past weights w_{L-1} .. w_1, oldest first, pre-scaled by h^alpha.
        self._past_weights = np.ascontiguousarray(weights[:, :0:-1] * self.step_gain[:, None])
        self._history_size = self.memory_length - 1
        # Each sample is written twice so the newest window is always one contiguous slice.
        self._buffer = np.zeros((self.channels, 2 * self._history_size))
        self._next = 0

    def reset(self) -> None:
        """Forget all past samples."""
        self._buffer.fill(0.0)
        self._next = 0

    def history_term(self) -> np.ndarray:
        """Return h^alpha * sum_{j=1}^{L-1} w_j x_{n-j}: the integral if the newest sample were zero."""
        if self._history_size == 0:
            return np.zeros(self.channels)
        window = self._buffer[:, self._next:self._next + self._history_size]
        return np.einsum('ij,ij->i', self._past_weights, window)

    def push(self, sample) -> None:
        """Store the newest sample (one value per channel)."""
        if self._history_size == 0:
            return
        self._buffer[:, self._next] = sample
        self._buffer[:, self._next + self._history_size] = sample
        self._next = (self._next + 1) % self._history_size

    def step(self, sample) -> np.ndarray:
        """Store `sample` and return the integral including it (no anti-windup)."""
        sample = np.asarray(sample, dtype=float)
        if sample.shape != (self.channels,) or not np.all(np.isfinite(sample)):
            raise ValueError(f'sample must be {self.channels} finite values, got {sample!r}')
        integral = self.history_term() + self.step_gain * sample
        self.push(sample)
        return integral


def integrate_signal(samples, alpha: float, sample_time: float, memory_length: int | None = None) -> np.ndarray:
    """Return I^alpha of a sampled signal at every sample (full memory when memory_length is None)."""
    samples = np.asarray(samples, dtype=float)
    if samples.ndim != 1 or samples.size == 0:
        raise ValueError(f'samples must be a non-empty 1-D array, got shape {samples.shape}')
    memory = samples.size if memory_length is None else memory_length
    integrator = FractionalIntegrator([alpha], sample_time, memory)
    return np.array([integrator.step(sample[None])[0] for sample in samples])
