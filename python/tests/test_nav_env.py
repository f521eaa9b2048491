"""parallax.NavEnv: the Gymnasium API over sim::NavEnv, checked against the C++ env driven from C++."""
import math

import numpy as np
import pytest

import parallax
import reference


def actions(steps, n=1, seed=0):
    # Forward-biased random actions, as a policy early in training flies.
    r = np.random.default_rng(seed)
    a = np.stack([r.uniform(0.5, 3.0, (steps, n)), r.uniform(-2, 2, (steps, n)), r.uniform(-0.5, 0.5, (steps, n)),
                  r.uniform(-1, 1, (steps, n))], axis=-1)
    return a.astype(np.float32)


@pytest.mark.parametrize("world,resolution,nav_dim", [("indoor", 64, 7), ("outdoor", 32, 10)])
def test_shapes_dtypes_and_spaces(world, resolution, nav_dim):
    env = parallax.NavEnv(world=world, resolution=resolution)
    obs, info = env.reset(seed=3)
    assert set(obs) == {"image", "nav"}
    assert obs["image"].shape == (resolution, resolution, 3) and obs["image"].dtype == np.uint8
    assert obs["nav"].shape == (nav_dim,) and obs["nav"].dtype == np.float32
    assert obs["image"].flags.c_contiguous and obs["image"].flags.writeable
    assert env.right_image().shape == (resolution, resolution, 3) and env.right_image().dtype == np.uint8
    assert env.depth().shape == (resolution, resolution) and env.depth().dtype == np.float32
    assert set(info) == {"collision", "success", "contact", "progress", "distance_to_goal", "time", "steps"}
    # Decision 15 and 16, written out by hand.
    img, nav = env.observation_space["image"], env.observation_space["nav"]
    assert img.shape == (resolution, resolution, 3) and img.dtype == np.uint8 and img.low.min() == 0 and img.high.max() == 255
    assert nav.shape == (nav_dim,) and nav.dtype == np.float32
    assert list(nav.high[:7]) == [40, 40, 40, 5, 5, 5, 2] and list(nav.low[:7]) == [-40, -40, -40, -5, -5, -5, -2]
    assert env.action_space.shape == (4,) and env.action_space.dtype == np.float32
    assert list(env.action_space.low) == [-1, -2, -1, -1] and list(env.action_space.high) == [3, 2, 1, 1]
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert isinstance(reward, float) and isinstance(terminated, bool) and isinstance(truncated, bool)
    assert env.observation_space.contains(obs)
    assert info["steps"] == 1 and info["time"] == pytest.approx(0.1)
    assert env.max_steps == 800


def test_observation_is_hovering_at_the_start_facing_the_goal():
    env = parallax.NavEnv()
    obs, info = env.reset(seed=7)
    ep = env.episode()
    assert list(ep["start"][[0, 2]]) == [-1.8, 3.0] and ep["goal"][0] == 32.0
    # The goal in the body frame is goal - start while hovering facing +x; nothing moves yet.
    assert obs["nav"][0] == pytest.approx(33.8)
    assert obs["nav"][1] == pytest.approx(ep["goal"][1] - ep["start"][1])
    assert list(obs["nav"][2:]) == [0] * 5
    assert info["distance_to_goal"] == pytest.approx(np.linalg.norm(ep["goal"] - ep["start"]))
    assert not np.array_equal(env.right_image(), obs["image"])  # the right eye sees from 0.48 m away


def test_seeds_fix_episodes_and_the_unseeded_sequence():
    a, b = parallax.NavEnv(), parallax.NavEnv()
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    assert np.array_equal(oa["image"], ob["image"]) and np.array_equal(oa["nav"], ob["nav"])
    oc, _ = b.reset(seed=12)
    assert not np.array_equal(oa["image"], oc["image"])
    # Unseeded resets continue the last seed's sequence, the same in both envs.
    b.reset(seed=11)
    for _ in range(2):
        oa, _ = a.reset()
        ob, _ = b.reset()
        assert np.array_equal(oa["image"], ob["image"]) and np.array_equal(oa["nav"], ob["nav"])
    assert a.seed == 11


def test_observations_are_independent_arrays():
    env = parallax.NavEnv(resolution=32)
    first, _ = env.reset(seed=1)
    kept = first["image"].copy()
    for _ in range(5):
        env.step(np.array([2, 0, 0, 0], np.float32))
    assert np.array_equal(first["image"], kept)  # a later step must not write into an earlier observation


@pytest.mark.parametrize("world,resolution", [("indoor", 64), ("outdoor", 32)])
def test_same_trajectory_as_the_cpp_env(reference_exe, world, resolution):
    steps, seed, params = 30, 5, {"time_limit": 1.0}  # 10-step episodes: the run crosses resets
    a = actions(steps, seed=seed)[:, 0]
    ref = reference.run(reference_exe, "nav", world, resolution, 1, seed, a[:, None], params)
    env = parallax.NavEnv(world=world, resolution=resolution, **params)
    got = []
    obs, info = env.reset(seed=seed)
    got.append((0, 0.0, False, False, obs, info))
    for t in range(steps):
        if env.done:
            obs, info = env.reset()  # episode k from Rng(seed).split(k), as the reference does
            got.append((0, 0.0, False, False, obs, info))
        obs, reward, terminated, truncated, info = env.step(a[t])
        got.append((1, reward, terminated, truncated, obs, info))
    assert len(got) == len(ref) and (ref["kind"] == 0).sum() >= 3
    for (kind, reward, terminated, truncated, obs, info), r in zip(got, ref):
        assert kind == r["kind"] and reward == r["reward"]
        assert terminated == bool(r["terminated"]) and truncated == bool(r["truncated"])
        assert np.array_equal(obs["nav"], r["nav"])
        assert np.array_equal(obs["image"], r["image"])
        assert info["progress"] == r["progress"] and info["distance_to_goal"] == r["distance_to_goal"]
    # The frames behind the last observation, and the state.
    last = ref[-1]
    assert np.array_equal(env.right_image(), last["right"]) and np.array_equal(env.depth(), last["depth"])
    assert np.array_equal(env.state()["position"], last["position"])


def test_crash_into_a_cylinder_stops_where_the_spheres_touch():
    # The C++ test's hand-built room: a 0.5 m cylinder at x = 5, flown into at 1 m/s from x = 0.
    env = parallax.NavEnv()
    env.reset(options={"start": (0, 0, 3), "goal": (30, 0, 3), "obstacles": [("cylinder", (5, 0, 0), 0.5, 6)]})
    total, info = 0.0, None
    while not env.done:
        _, reward, terminated, truncated, info = env.step(np.array([1, 0, 0, 0], np.float32))
        total += reward
    assert terminated and not truncated and info["collision"] and not info["success"]
    assert info["contact"] == "obstacle"
    x = env.state()["position"][0]
    assert x == pytest.approx(5 - 0.5 - 0.25, rel=0.01)  # centre distance = cylinder + drone radius
    assert total == pytest.approx(x - 5.0, rel=1e-4)  # distance gained, then the -5 penalty
    with pytest.raises(parallax.Error, match="reset"):
        env.step(np.zeros(4, np.float32))


def test_success_pays_the_bonus_and_heading_rotates_the_goal():
    env = parallax.NavEnv()
    obs, _ = env.reset(options={"start": (0, 0, 3), "goal": (10, 0, 3), "yaw": math.pi / 2})
    assert obs["nav"][0] == pytest.approx(0, abs=1e-5) and obs["nav"][1] == pytest.approx(-10)  # goal to the right
    env.reset(options={"start": (27, 2, 3), "goal": (32, 0, 3)})
    info = None
    while not env.done:
        _, reward, terminated, _, info = env.step(np.array([2, 0, 0, 0], np.float32))
    assert info["success"] and reward > 19
    assert env.state()["position"][0] > 32


def test_bad_input_names_the_problem():
    with pytest.raises(parallax.Error, match="did you mean 'baseline'"):
        parallax.NavEnv(baselin=0.3)
    with pytest.raises(parallax.Error, match="'indoor' or 'outdoor'"):
        parallax.NavEnv(world="forest")
    with pytest.raises(parallax.Error, match="64 or 32"):
        parallax.NavEnv(resolution=48)
    env = parallax.NavEnv(resolution=32, render_right=False)
    env.reset(seed=0)
    with pytest.raises(parallax.Error, match="4 numbers"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(parallax.Error, match="render_right=False"):
        env.right_image()
    with pytest.raises(parallax.Error, match="unknown option"):
        env.reset(options={"start": (0, 0, 3), "goal": (1, 0, 3), "speed": 2})
    assert env.params["render_right"] is False and env.params["baseline"] == pytest.approx(0.48)
