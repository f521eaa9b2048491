"""parallax: the navigation simulator, stereo renderer and SGM of the parallax C++ toolkit, with the
Gymnasium API.

    import numpy as np, parallax
    env = parallax.NavEnv(world="indoor", resolution=64)
    obs, info = env.reset(seed=42)                 # obs["image"] (64, 64, 3) uint8, obs["nav"] (7,) float32
    obs, reward, terminated, truncated, info = env.step(np.array([1, 0, 0, 0], np.float32))
    right, depth = env.right_image(), env.depth()  # the stereo partner and the left view's depth

NavEnv wraps sim::NavEnv (SPEC Decisions 11-17): 10 Hz, 80 s episodes, action (vx, vy, vz) m/s in
the heading frame and yaw rate rad/s, clipped to action_space. VecEnv wraps sim::VecEnv: N envs
stepped in parallel on C++ threads with the GIL released, auto-resetting in the same step (see
VecEnv). Keyword arguments beyond world/resolution set sim::NavEnvParams fields (evaluation,
time_limit, baseline, render_right, supersample, flight={...}, ...); unknown ones raise
parallax.Error with a suggestion.
"""
import json as _json

import numpy as _np

from . import spaces
from ._core import (ACTION_HIGH, ACTION_LOW, CONTACTS, INVALID_DISPARITY, NAV_HIGH_OUTDOOR, NAV_LOW_OUTDOOR, Error,
                    ThreadPool, __version__, _NavEnv, _VecEnv, render_stereo, sgm)

__all__ = ["NavEnv", "VecEnv", "render_stereo", "sgm", "ThreadPool", "Error", "CONTACTS", "INVALID_DISPARITY", "spaces"]


def _params_json(params):
    return _json.dumps(params) if params else ""


def _single_spaces(resolution, nav_dim):
    obs = spaces.dict_space({
        "image": spaces.box(0, 255, (resolution, resolution, 3), _np.uint8),
        "nav": spaces.box(NAV_LOW_OUTDOOR[:nav_dim], NAV_HIGH_OUTDOOR[:nav_dim], (nav_dim,), _np.float32),
    })
    return obs, spaces.box(ACTION_LOW, ACTION_HIGH, (4,), _np.float32)


class NavEnv(_NavEnv):
    """The thesis's navigation task as a Gymnasium environment.

    NavEnv(world="indoor" | "outdoor", resolution=64 | 32, **params)
      reset(seed=None, options=None) -> (obs, info)
      step(action) -> (obs, reward, terminated, truncated, info)
    obs = {"image": (H, W, 3) uint8 left camera, "nav": float32 [goal - p (body), v (body), w_z
    (, p world outdoors)]}, 7 floats indoors and 10 outdoors. info: collision, success, contact
    (a name from CONTACTS), progress, distance_to_goal, time, steps. reset(seed=s) is the C++
    env.reset(s) bit for bit; later reset() calls without a seed continue that seed's sequence
    (episode k from Rng(s).split(k)); the first unseeded reset draws a seed from the OS.
    options={"start": (x, y, z), "goal": (x, y, z), "yaw": rad, "obstacles": [(kind, (x, y, z),
    radius, height), ...], "bounds": (x0, x1, y0, y1, z0, z1, walls)} flies a hand-built episode
    (collisions only, nothing is drawn), as the C++ tests do.
    Each observation is a fresh array (one copy from the render target); right_image(), depth()
    and disparity() return the current frame's stereo partner, depth (m, inf = sky) and ground-truth
    disparity (px, 0 = sky). One env is not for concurrent calls from several Python threads.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, world="indoor", resolution=64, render_mode=None, **params):
        super().__init__(world, resolution, _params_json(params))
        self.render_mode = render_mode
        self.observation_space, self.action_space = _single_spaces(self.resolution, self.nav_dim)
        self.reward_range = (-float("inf"), float("inf"))
        self.spec = None

    @property
    def params(self):
        """The effective sim::NavEnvParams, as a dict (the JSON config's keys)."""
        return _json.loads(self.params_json())

    @property
    def unwrapped(self):
        return self

    def render(self):
        """The left camera's frame, (H, W, 3) uint8 (render_mode "rgb_array")."""
        return self.left_image()

    def close(self):
        pass

    def __repr__(self):
        return f"parallax.NavEnv(world={self.world!r}, resolution={self.resolution})"


class VecEnv(_VecEnv):
    """N NavEnvs stepped in parallel (C++ threads, GIL released), as a Gymnasium vector env.

    VecEnv(n, world="indoor", resolution=64, threads=None, **params)  (threads: min(n, cores))
      reset(seed=None) -> (obs, info);  step(actions (n, 4)) -> (obs, rewards, terminated, truncated, info)
    obs = {"image": (n, H, W, 3) uint8, "nav": (n, nav_dim) float32}; rewards float32, terminated
    and truncated bool, all (n,); info: one (n,) array per key (contact as codes into CONTACTS).
    Env i's k-th episode comes from Rng(seed).split(i).split(k) (sim::VecEnv), so results depend on
    the seed only, never on the thread count.

    Auto-reset is same-step, as SB3's VecEnv and Gymnasium 0.26-0.29's vector envs (not Gymnasium
    1.x's next-step reset): when env i's episode ends in a step, that step's obs[i] is already the
    first observation of its next episode, its reward and flags are the ended episode's last, and
    info["final_observation"][i] / info["final_info"][i] hold the terminal observation and info
    (object arrays, None elsewhere; masks info["_final_observation"], info["_final_info"]); those
    keys appear only in steps where some episode ended. right_images(), depths() and disparities()
    are the current frames, (n, H, W, 3) uint8 and (n, H, W) float32.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "autoreset_mode": "same-step"}

    def __init__(self, n, world="indoor", resolution=64, threads=None, **params):
        super().__init__(n, world, resolution, threads, _params_json(params))
        self.single_observation_space, self.single_action_space = _single_spaces(self.resolution, self.nav_dim)
        s, d = self.resolution, self.nav_dim
        self.observation_space = spaces.dict_space({
            "image": spaces.box(0, 255, (n, s, s, 3), _np.uint8),
            "nav": spaces.box(_np.tile(NAV_LOW_OUTDOOR[:d], (n, 1)), _np.tile(NAV_HIGH_OUTDOOR[:d], (n, 1)), (n, d), _np.float32),
        })
        self.action_space = spaces.box(_np.tile(ACTION_LOW, (n, 1)), _np.tile(ACTION_HIGH, (n, 1)), (n, 4), _np.float32)

    @property
    def unwrapped(self):
        return self

    def render(self):
        return self.left_images()

    def close(self):
        pass

    def __repr__(self):
        return f"parallax.VecEnv({self.num_envs}, world={self.world!r}, resolution={self.resolution}, threads={self.threads})"
