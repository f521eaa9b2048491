"""parallax.VecEnv: batched Gymnasium API over sim::VecEnv, same-step autoreset, C++ parity."""
import numpy as np
import pytest

import parallax
import reference
from test_nav_env import actions


def test_shapes_and_spaces():
    envs = parallax.VecEnv(3, world="outdoor", resolution=32, threads=2)
    assert envs.num_envs == 3 and envs.threads == 2 and envs.metadata["autoreset_mode"] == "same-step"
    obs, info = envs.reset(seed=1)
    assert obs["image"].shape == (3, 32, 32, 3) and obs["image"].dtype == np.uint8
    assert obs["nav"].shape == (3, 10) and obs["nav"].dtype == np.float32
    assert envs.single_observation_space["image"].shape == (32, 32, 3)
    assert envs.single_action_space.shape == (4,)
    assert envs.observation_space["nav"].shape == (3, 10) and envs.action_space.shape == (3, 4)
    assert envs.observation_space.contains(obs)
    obs, rewards, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert rewards.shape == (3,) and rewards.dtype == np.float32
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_ and terminated.shape == (3,)
    for key in ("collision", "success", "contact", "progress", "distance_to_goal", "time", "steps"):
        assert info[key].shape == (3,)
    assert list(info["steps"]) == [1, 1, 1]
    assert envs.right_images().shape == (3, 32, 32, 3) and envs.depths().shape == (3, 32, 32)
    assert np.array_equal(envs.left_images(), obs["image"])
    with pytest.raises(parallax.Error, match=r"\(3, 4\)"):
        envs.step(np.zeros((2, 4), np.float32))


def test_same_steps_as_the_cpp_vec_env_on_any_thread_count(reference_exe):
    n, steps, seed, params = 3, 16, 21, {"time_limit": 0.7}  # 7-step episodes: every env auto-resets twice
    a = actions(steps, n, seed=seed)
    ref = reference.run(reference_exe, "vec", "indoor", 32, n, seed, a, params).reshape(steps + 1, n)
    for threads in (1, 2):
        envs = parallax.VecEnv(n, world="indoor", resolution=32, threads=threads, **params)
        obs, _ = envs.reset(seed=seed)
        assert np.array_equal(obs["image"], ref[0]["image"]) and np.array_equal(obs["nav"], ref[0]["nav"])
        ended = 0
        for t in range(steps):
            obs, rewards, terminated, truncated, info = envs.step(a[t])
            r = ref[t + 1]
            assert np.array_equal(rewards, r["reward"].astype(np.float32))
            assert np.array_equal(terminated, r["terminated"] != 0) and np.array_equal(truncated, r["truncated"] != 0)
            assert np.array_equal(obs["image"], r["image"]) and np.array_equal(obs["nav"], r["nav"])
            assert np.array_equal(info["progress"], r["progress"])
            assert np.array_equal(envs.right_images(), r["right"]) and np.array_equal(envs.depths(), r["depth"])
            done = terminated | truncated
            if done.any():
                ended += done.sum()
                assert np.array_equal(info["_final_observation"], done)
                for i in np.flatnonzero(done):
                    final = info["final_observation"][i]
                    assert np.array_equal(final["image"], r["final_image"][i]) and np.array_equal(final["nav"], r["final_nav"][i])
                    assert info["final_info"][i]["steps"] == info["steps"][i]
                assert all(info["final_observation"][i] is None for i in np.flatnonzero(~done))
            else:
                assert "final_observation" not in info
        assert ended >= 2 * n


def test_autoreset_is_same_step():
    # 5-step episodes flown gently: every env is truncated in step 5 together.
    envs = parallax.VecEnv(2, resolution=32, time_limit=0.5)
    obs0, info0 = envs.reset(seed=4)
    assert list(info0["steps"]) == [0, 0] and (info0["distance_to_goal"] > 33).all()  # the new episodes' infos
    hover = np.zeros((2, 4), np.float32)
    go = np.tile(np.array([1, 0, 0, 0], np.float32), (2, 1))
    for t in range(4):
        obs, rewards, terminated, truncated, info = envs.step(go)
        assert not (terminated | truncated).any()
    obs, rewards, terminated, truncated, info = envs.step(hover)
    assert list(truncated) == [True, True] and not terminated.any()
    assert list(info["steps"]) == [5, 5]  # the ended episode's info ...
    for i in range(2):
        final = info["final_observation"][i]
        assert final["nav"][0] < obs0["nav"][i][0] - 0.05  # ... its terminal observation: closer to the goal
        # ... and obs is already the next episode's first: hovering at x = -1.8, zero velocity.
        assert envs.state(i)["position"][0] == pytest.approx(-1.8)
        assert list(obs["nav"][i][3:]) == [0, 0, 0, 0]
        assert obs["nav"][i][0] == pytest.approx(33.8)
    obs, rewards, terminated, truncated, info = envs.step(hover)
    assert list(info["steps"]) == [1, 1] and "final_observation" not in info


def test_seeds_and_errors():
    a = parallax.VecEnv(2, resolution=32, threads=1)
    b = parallax.VecEnv(2, resolution=32, threads=2)
    oa, _ = a.reset(seed=9)
    ob, _ = b.reset(seed=9)
    assert np.array_equal(oa["image"], ob["image"])
    assert not np.array_equal(oa["image"][0], oa["image"][1])  # env i has its own stream
    with pytest.raises(parallax.Error, match="reset"):
        parallax.VecEnv(1, resolution=32).step(np.zeros((1, 4), np.float32))
    with pytest.raises(parallax.Error, match="at least one"):
        parallax.VecEnv(0)
