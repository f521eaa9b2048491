"""A torch policy stepping a VecEnv: the loop a PyTorch / SB3 user writes (skipped without torch)."""
import numpy as np
import pytest

import parallax

torch = pytest.importorskip("torch")


def test_torch_policy_steps_a_vec_env():
    torch.manual_seed(0)
    n, s = 4, 32
    envs = parallax.VecEnv(n, world="indoor", resolution=s, threads=2, time_limit=1.0)
    low, high = torch.from_numpy(envs.single_action_space.low), torch.from_numpy(envs.single_action_space.high)
    encoder = torch.nn.Sequential(torch.nn.Conv2d(3, 8, 4, stride=4), torch.nn.ReLU(), torch.nn.Flatten(), torch.nn.Linear(8 * 8 * 8, 16))
    head = torch.nn.Sequential(torch.nn.Linear(16 + envs.nav_dim, 32), torch.nn.Tanh(), torch.nn.Linear(32, 4))
    obs, _ = envs.reset(seed=0)
    total, ended = np.zeros(n), 0
    for _ in range(25):
        with torch.no_grad():
            image = torch.from_numpy(obs["image"]).permute(0, 3, 1, 2).float() / 255  # NHWC uint8 -> NCHW
            nav = torch.from_numpy(obs["nav"])
            a = head(torch.cat([encoder(image), nav], dim=1))
            action = low + (high - low) * torch.sigmoid(a)
        obs, rewards, terminated, truncated, info = envs.step(action.numpy())
        total += rewards
        ended += int((terminated | truncated).sum())
    assert np.isfinite(total).all() and ended >= n  # 10-step episodes: every env has ended at least once
    assert obs["image"].shape == (n, s, s, 3)
