"""Observation and action spaces with the attributes of gymnasium.spaces.Box and Dict.

Gymnasium is not a Debian package, so parallax does not need it: `Box` and `Dict` here carry the
attributes PyTorch / SB3 code reads (shape, dtype, low, high, contains, sample, seed). When
gymnasium is importable, `box()` and `dict_space()` return real gymnasium spaces instead, so
wrappers that check `isinstance(space, gymnasium.spaces.Box)` accept them.
"""
import numpy as np

try:  # pragma: no cover - gymnasium is optional
    import gymnasium as _gymnasium
except ImportError:  # the Debian machines have no gymnasium
    _gymnasium = None


class Box:
    """A box in R^n (or the uint8 image cube), as gymnasium.spaces.Box: low <= x <= high elementwise."""

    def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
        self.dtype = np.dtype(dtype)
        if shape is None:
            shape = np.shape(low) if np.ndim(low) else np.shape(high)
        self.shape = tuple(int(s) for s in shape)
        self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), self.shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), self.shape).copy()
        if np.any(self.low > self.high):
            raise ValueError("parallax.spaces.Box: low must be <= high")
        self._rng = np.random.default_rng(seed)

    def seed(self, seed=None):
        self._rng = np.random.default_rng(seed)
        return [seed]

    def sample(self):
        if self.dtype.kind in "ui":
            return self._rng.integers(self.low, self.high, endpoint=True, dtype=self.dtype)
        return self._rng.uniform(self.low, self.high).astype(self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    __contains__ = contains

    @property
    def is_bounded(self):
        return True

    def __eq__(self, other):
        return (isinstance(other, Box) and self.shape == other.shape and self.dtype == other.dtype
                and np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high))

    def __repr__(self):
        lo, hi = (self.low.flat[0], self.high.flat[0]) if self.low.size and np.all(self.low == self.low.flat[0]) and np.all(
            self.high == self.high.flat[0]) else (self.low, self.high)
        return f"Box({lo}, {hi}, {self.shape}, {self.dtype})"


class Dict:
    """Named sub-spaces, as gymnasium.spaces.Dict (keys in insertion order)."""

    def __init__(self, spaces, seed=None):
        self.spaces = dict(spaces)
        self.shape = None
        self.dtype = None
        if seed is not None:
            self.seed(seed)

    def seed(self, seed=None):
        for i, s in enumerate(self.spaces.values()):
            s.seed(None if seed is None else seed + i)
        return [seed]

    def sample(self):
        return {k: s.sample() for k, s in self.spaces.items()}

    def contains(self, x):
        return isinstance(x, dict) and x.keys() == self.spaces.keys() and all(s.contains(x[k]) for k, s in self.spaces.items())

    __contains__ = contains

    def __getitem__(self, key):
        return self.spaces[key]

    def keys(self):
        return self.spaces.keys()

    def items(self):
        return self.spaces.items()

    def __iter__(self):
        return iter(self.spaces)

    def __len__(self):
        return len(self.spaces)

    def __eq__(self, other):
        return isinstance(other, Dict) and self.spaces == other.spaces

    def __repr__(self):
        return "Dict(" + ", ".join(f"{k!r}: {s}" for k, s in self.spaces.items()) + ")"


def box(low, high, shape, dtype):
    """A gymnasium Box when gymnasium is importable, else parallax.spaces.Box."""
    if _gymnasium is not None:  # pragma: no cover
        return _gymnasium.spaces.Box(low=low, high=high, shape=shape, dtype=dtype)
    return Box(low, high, shape, dtype)


def dict_space(spaces):
    if _gymnasium is not None:  # pragma: no cover
        return _gymnasium.spaces.Dict(spaces)
    return Dict(spaces)
