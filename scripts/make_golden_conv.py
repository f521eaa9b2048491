#!/usr/bin/python3
"""Writes tests/data/conv2d_golden.json: torch.nn.functional.conv2d cases for tests/layers/conv2d_test.cpp.

Each case stores, in PyTorch layouts (NCHW activations, OIHW kernels), the input x, the weight and
bias, the output y, a fixed cotangent r and the gradients of sum(y * r) with respect to x, the
weight and the bias. Inputs are drawn in float32 and then computed in float64, so the float layer
and the double layer can both be checked against the same numbers. Run from the repo root with
Debian's python3-torch: /usr/bin/python3 scripts/make_golden_conv.py
"""
import json
import os

import torch

CASES = [
    # name, batch, (H, W, C), out, kernel, stride, padding, bias
    ("k3_s1_p1", 2, (6, 5, 3), 4, 3, 1, 1, True),
    ("k3_s2_p1", 2, (7, 6, 2), 3, 3, 2, 1, False),
    ("k2_s2_p0", 1, (6, 6, 3), 5, 2, 2, 0, True),
    ("k1_s1_p0", 2, (4, 3, 5), 6, 1, 1, 0, True),
]


def flat(t):
    return [float(v) for v in t.detach().reshape(-1).tolist()]


def main():
    torch.manual_seed(20230613)
    cases = []
    for name, n, (h, w, c), out, k, s, p, has_bias in CASES:
        x = torch.rand(n, c, h, w).float().double().requires_grad_()
        bound = 1.0 / (c * k * k) ** 0.5
        wt = ((torch.rand(out, c, k, k) * 2 - 1) * bound).float().double().requires_grad_()
        b = ((torch.rand(out) * 2 - 1) * bound).float().double().requires_grad_() if has_bias else None
        y = torch.nn.functional.conv2d(x, wt, b, stride=s, padding=p)
        r = (torch.rand(y.shape) * 2 - 1).float().double()
        (y * r).sum().backward()
        case = {
            "name": name, "batch": n, "height": h, "width": w, "in_channels": c, "out_channels": out,
            "kernel": k, "stride": s, "padding": p, "bias": has_bias,
            "out_height": y.shape[2], "out_width": y.shape[3],
            "x_nchw": flat(x), "weight_oihw": flat(wt), "y_nchw": flat(y), "r_nchw": flat(r),
            "dx_nchw": flat(x.grad), "dweight_oihw": flat(wt.grad),
        }
        if has_bias:
            case["bias_values"] = flat(b)
            case["dbias"] = flat(b.grad)
        cases.append(case)
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data")
    os.makedirs(root, exist_ok=True)
    path = os.path.join(root, "conv2d_golden.json")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump({"format": "parallax-conv2d-golden-v1", "torch": torch.__version__, "cases": cases}, f,
                  separators=(",", ":"))
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    print(f"wrote {path} ({os.path.getsize(path)} bytes, {len(cases)} cases)")


if __name__ == "__main__":
    main()
