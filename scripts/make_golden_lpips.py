#!/usr/bin/python3
"""Golden LPIPS distances for tests/vision/lpips_test.cpp, with hash-generated weights (no download).

Writes tests/data/vision_lpips_golden.json: two pairs of 16x24 RGB images (uint8) and the distances
the torch network of scripts/lpips_reference.py computes on them (float64, to keep the comparison
about the C++ code and not float32 rounding).
Run: /usr/bin/python3 scripts/make_golden_lpips.py
"""
import json
import os

import numpy as np
import torch

from lpips_reference import Lpips, hash_weights, state_dict_names

H, W = 16, 24


def main():
    tensors = {name: hash_weights(name, shape).astype(np.float64) for name, shape in state_dict_names()}
    net = Lpips(tensors).double()
    rng = np.random.default_rng(5)
    a = rng.integers(0, 256, (2, H, W, 3), dtype=np.uint8)
    b = np.clip(a.astype(np.int64) + rng.integers(-40, 41, a.shape), 0, 255).astype(np.uint8)
    b[1] = 255 - a[1]  # one pair far apart
    x0 = torch.from_numpy(a.astype(np.float64) / 255).permute(0, 3, 1, 2)
    x1 = torch.from_numpy(b.astype(np.float64) / 255).permute(0, 3, 1, 2)
    with torch.no_grad():
        d = net(x0, x1).tolist()
        same = net(x0, x0).tolist()
    print("distances", d, "identical", same)
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "vision_lpips_golden.json")
    with open(out, "w") as f:
        json.dump({"generator": "scripts/make_golden_lpips.py", "height": H, "width": W,
                   "x0_u8": a.reshape(-1).tolist(), "x1_u8": b.reshape(-1).tolist(), "distance": d}, f)
    print("wrote", os.path.normpath(out), os.path.getsize(out), "bytes")


if __name__ == "__main__":
    main()
