"""parallax.render_stereo and parallax.sgm: shapes, and geometry checked against the rig's formula."""
import math

import numpy as np
import pytest

import parallax

FX = 32 / math.tan(math.radians(91 / 2))  # 64 px, 91 deg (SPEC Decision 12): f = (W / 2) / tan(hfov / 2)


def agreement(left, right, depth, baseline):
    """Fraction of left pixels whose colour reappears in the right image at x - fx B / Z."""
    ok = total = 0
    for y, x in zip(*np.nonzero(np.isfinite(depth))):
        xr = int(round(x - FX * baseline / depth[y, x]))
        if xr < 0:
            continue
        total += 1
        ok += np.abs(left[y, x].astype(int) - right[y, xr].astype(int)).sum() < 30
    return ok / total


def test_render_stereo_shapes_and_determinism():
    left, right, depth = parallax.render_stereo(world="outdoor", seed=2, width=48, height=32, yaw=0.3)
    assert left.shape == right.shape == (32, 48, 3) and left.dtype == right.dtype == np.uint8
    assert depth.shape == (32, 48) and depth.dtype == np.float32
    assert np.isinf(depth).any() and np.isfinite(depth).any()  # outdoors: sky above, ground below
    again = parallax.render_stereo(world="outdoor", seed=2, width=48, height=32, yaw=0.3)
    assert all(np.array_equal(a, b) for a, b in zip((left, right, depth), again))
    q = (math.cos(0.15), 0, 0, math.sin(0.15))  # the same heading as a quaternion (w, x, y, z)
    turned = parallax.render_stereo(world="outdoor", seed=2, width=48, height=32, quaternion=q)[0]
    assert (np.abs(turned.astype(int) - left).max(axis=2) <= 2).mean() > 0.98  # equal up to float rounding of the pose
    with pytest.raises(parallax.Error, match="'indoor' or 'outdoor'"):
        parallax.render_stereo(world="moon")


def test_render_stereo_right_view_is_the_left_shifted_by_fx_b_over_z():
    left, right, depth = parallax.render_stereo(world="indoor", seed=3)
    assert np.isfinite(depth).all()  # a closed warehouse: no sky
    assert agreement(left, right, depth, 0.48) > 0.8
    # The test can fail: with no shift, or twice the baseline, far fewer colours line up.
    assert agreement(left, right, depth, 0.0) < 0.7 and agreement(left, right, depth, 0.96) < 0.7


def test_env_depth_and_disparity_agree_with_the_rig():
    env = parallax.NavEnv()
    env.reset(seed=5)
    depth, disparity = env.depth(), env.disparity()
    k = env.intrinsics
    assert k["fx"] == pytest.approx(FX) and k["baseline"] == pytest.approx(0.48) and k["cx"] == 31.5
    finite = np.isfinite(depth)
    np.testing.assert_allclose(disparity[finite], FX * 0.48 / depth[finite], rtol=1e-5)
    assert (disparity[~finite] == 0).all()


def test_sgm_recovers_a_synthetic_shift():
    rng = np.random.default_rng(0)
    shift, h, w = 6, 40, 96
    scene = rng.integers(0, 256, (h, w + shift), dtype=np.uint8)
    left, right = scene[:, :w], scene[:, shift:]  # right[x - shift] = scene[x] = left[x]
    d = parallax.sgm(np.ascontiguousarray(left), np.ascontiguousarray(right), num_disparities=16)
    assert d.shape == (h, w) and d.dtype == np.float32
    inner = d[4:-4, 20:-4]
    valid = inner[inner != parallax.INVALID_DISPARITY]
    assert valid.size > 0.9 * inner.size
    assert np.abs(valid - shift).max() < 0.5
    assert (d[:, :15] == parallax.INVALID_DISPARITY).all()  # no candidate fits left of num_disparities - 1
    # RGB inputs are converted to grey; the other aggregations find the same shift.
    rgb = np.repeat(left[..., None], 3, axis=2), np.repeat(right[..., None], 3, axis=2)
    for paths in ("four", "three_way"):
        e = parallax.sgm(*rgb, num_disparities=16, paths=paths, pool=parallax.ThreadPool(2))
        assert np.median(e[4:-4, 20:-4]) == pytest.approx(shift, abs=0.25)


def test_sgm_on_a_rendered_pair_matches_the_ground_truth():
    left, right, depth = parallax.render_stereo(world="indoor", seed=3)
    truth = FX * 0.48 / depth
    d = parallax.sgm(left, right, num_disparities=32)
    valid = d >= 0
    assert valid.mean() > 0.3
    err = np.abs(d[valid] - truth[valid])
    assert np.median(err) < 0.6 and (err < 1).mean() > 0.85


def test_sgm_bad_input():
    a = np.zeros((8, 40), np.uint8)
    with pytest.raises(parallax.Error, match="same size"):
        parallax.sgm(a, np.zeros((8, 41), np.uint8), num_disparities=8)
    with pytest.raises(parallax.Error, match="wider"):
        parallax.sgm(a, a, num_disparities=64)
    with pytest.raises(parallax.Error, match="paths"):
        parallax.sgm(a, a, num_disparities=8, paths="two")
    with pytest.raises(parallax.Error, match="grey"):
        parallax.sgm(np.zeros((8, 40, 2), np.uint8), a, num_disparities=8)
