"""Box spaces: gymnasium.spaces.Box when gymnasium is importable, else vvc's own Box.

vvc's Box has the attributes and methods the package's users rely on
(``low``, ``high``, ``shape``, ``dtype``, ``sample()``, ``contains()``, ``seed()``)
with gymnasium's semantics: ``sample()`` draws uniformly in a bounded box (normal
draws where a side is unbounded), ``contains(x)`` checks shape, dtype kind and
bounds.
"""

import numpy as np

try:  # gymnasium is optional (not a Debian package); any version with spaces.Box
    import gymnasium as _gymnasium
    from gymnasium.spaces import Box as _GymBox
except ImportError:  # pragma: no cover - depends on the machine
    _gymnasium = None
    _GymBox = None

__all__ = ["Box", "make_box", "HAVE_GYMNASIUM"]

HAVE_GYMNASIUM = _GymBox is not None


class Box:
    """A box [low, high] of float arrays (gymnasium.spaces.Box's interface)."""

    def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
        self.dtype = np.dtype(dtype)
        if shape is None:
            shape = np.shape(low) if np.ndim(low) else np.shape(high)
        self.shape = tuple(int(s) for s in shape)
        self.low = np.full(self.shape, low, dtype=self.dtype) if np.ndim(low) == 0 else np.asarray(low, self.dtype)
        self.high = np.full(self.shape, high, dtype=self.dtype) if np.ndim(high) == 0 else np.asarray(high, self.dtype)
        if self.low.shape != self.shape or self.high.shape != self.shape:
            raise ValueError(f"Box: low {self.low.shape} and high {self.high.shape} must have shape {self.shape}")
        if np.any(self.low > self.high):
            raise ValueError("Box: low must not exceed high")
        self._rng = np.random.default_rng(seed)

    @property
    def np_random(self):
        return self._rng

    def seed(self, seed=None):
        """Reseeds sample()'s generator; returns [seed] as gymnasium does."""
        self._rng = np.random.default_rng(seed)
        return [seed]

    def is_bounded(self, manner="both"):
        below, above = bool(np.all(np.isfinite(self.low))), bool(np.all(np.isfinite(self.high)))
        return {"both": below and above, "below": below, "above": above}[manner]

    def sample(self):
        low = self.low.astype(np.float64)
        high = self.high.astype(np.float64)
        out = np.empty(self.shape, dtype=np.float64)
        bounded = np.isfinite(low) & np.isfinite(high)
        out[bounded] = self._rng.uniform(low[bounded], high[bounded])
        lower_only = np.isfinite(low) & ~np.isfinite(high)
        upper_only = ~np.isfinite(low) & np.isfinite(high)
        free = ~np.isfinite(low) & ~np.isfinite(high)
        out[lower_only] = low[lower_only] + self._rng.exponential(size=int(lower_only.sum()))
        out[upper_only] = high[upper_only] - self._rng.exponential(size=int(upper_only.sum()))
        out[free] = self._rng.normal(size=int(free.sum()))
        return out.astype(self.dtype)

    def contains(self, x):
        if not isinstance(x, np.ndarray):
            try:
                x = np.asarray(x, dtype=self.dtype)
            except (TypeError, ValueError):
                return False
        return bool(
            np.can_cast(x.dtype, self.dtype)
            and x.shape == self.shape
            and np.all(x >= self.low)
            and np.all(x <= self.high)
        )

    def __contains__(self, x):
        return self.contains(x)

    def __eq__(self, other):
        return (
            isinstance(other, Box)
            and self.shape == other.shape
            and self.dtype == other.dtype
            and np.array_equal(self.low, other.low)
            and np.array_equal(self.high, other.high)
        )

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"


def make_box(low, high, shape, dtype):
    """gymnasium.spaces.Box(low, high, shape, dtype) when gymnasium is there, else vvc's Box."""
    cls = _GymBox if _GymBox is not None else Box
    return cls(low=low, high=high, shape=shape, dtype=dtype)
