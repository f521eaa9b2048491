"""parallax.spaces: the gymnasium.spaces.Box / Dict look-alikes used when gymnasium is absent."""
import numpy as np
import pytest

from parallax import spaces


def test_box_attributes_contains_and_sample():
    b = spaces.Box(np.array([-1, -2], np.float32), np.array([3, 2], np.float32), (2,), np.float32, seed=1)
    assert b.shape == (2,) and b.dtype == np.float32 and list(b.low) == [-1, -2] and list(b.high) == [3, 2]
    for _ in range(20):
        x = b.sample()
        assert x.dtype == np.float32 and b.contains(x)
    assert not b.contains(np.array([3.5, 0], np.float32)) and not b.contains(np.zeros(3, np.float32))
    img = spaces.Box(0, 255, (4, 4, 3), np.uint8)
    assert img.low.shape == (4, 4, 3) and img.sample().dtype == np.uint8
    assert b == spaces.Box(np.array([-1, -2]), np.array([3, 2]), (2,), np.float32) and b != img
    with pytest.raises(ValueError):
        spaces.Box(1, 0, (1,), np.float32)


def test_box_seeding_repeats_samples():
    a, b = spaces.Box(0, 1, (3,), np.float32, seed=5), spaces.Box(0, 1, (3,), np.float32, seed=5)
    assert np.array_equal(a.sample(), b.sample())


def test_dict_space():
    d = spaces.Dict({"image": spaces.Box(0, 255, (2, 2, 3), np.uint8), "nav": spaces.Box(-1, 1, (3,), np.float32)})
    assert list(d.keys()) == ["image", "nav"] and d["nav"].shape == (3,) and len(d) == 2
    x = d.sample()
    assert d.contains(x)
    x["nav"] = np.full(3, 2, np.float32)
    assert not d.contains(x) and not d.contains({"image": x["image"]})
