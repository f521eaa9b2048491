"""Runs python/tests/reference_trajectory.cpp (the C++ env driven from C++) and reads its records."""
import json
import os
import subprocess
import tempfile

import numpy as np


def record_dtype(resolution, nav_dim):
    s = resolution
    return np.dtype([
        ("kind", "<f8"), ("reward", "<f8"), ("terminated", "<f8"), ("truncated", "<f8"), ("position", "<f8", (3,)),
        ("progress", "<f8"), ("distance_to_goal", "<f8"),
        ("nav", "<f4", (nav_dim,)), ("final_nav", "<f4", (nav_dim,)),
        ("image", "u1", (s, s, 3)), ("right", "u1", (s, s, 3)), ("final_image", "u1", (s, s, 3)),
        ("depth", "<f4", (s, s)),
    ])


def run(exe, mode, world, resolution, n, seed, actions, params=None):
    """actions: (steps, n, 4) float32. Returns the records as a structured numpy array."""
    actions = np.ascontiguousarray(actions, dtype="<f4")
    steps = actions.shape[0]
    nav_dim = 7 if world == "indoor" else 10
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "trajectory.bin")
        args = [exe, mode, world, str(resolution), str(n), str(seed), str(steps), out]
        if params:
            args.append(json.dumps(params))
        subprocess.run(args, input=actions.tobytes(), check=True)
        return np.fromfile(out, dtype=record_dtype(resolution, nav_dim))
