#!/usr/bin/python3
"""PyTorch baseline for bench/layers/conv2d_bench: torch.nn.Conv2d(C, Out, K, S, P) forward and forward+backward.

Reads lines "name batch H W C Out K S P" on stdin, prints "name fwd_seconds fwdbwd_seconds layout" with
the median of `runs` for the faster of NCHW and channels_last (both go through MKL-DNN when the build
has it). Usage: conv2d_torch.py threads runs. Run with /usr/bin/python3 (Debian's python3-torch)."""
import statistics
import sys
import time

import torch


def median(runs, f):
    f()
    t = []
    for _ in range(runs):
        a = time.perf_counter()
        f()
        t.append(time.perf_counter() - a)
    return statistics.median(t)


def main():
    torch.set_num_threads(int(sys.argv[1]) if len(sys.argv) > 1 else 1)
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    torch.manual_seed(0)
    for line in sys.stdin:
        f = line.split()
        if len(f) != 9:
            continue
        name = f[0]
        n, h, w, c, o, k, s, p = map(int, f[1:])
        best = None
        for layout in ("nchw", "nhwc"):
            fmt = torch.channels_last if layout == "nhwc" else torch.contiguous_format
            conv = torch.nn.Conv2d(c, o, k, s, p).to(memory_format=fmt)
            x = torch.rand(n, c, h, w).contiguous(memory_format=fmt)
            xg = x.clone().requires_grad_()
            with torch.no_grad():
                fwd = median(runs, lambda: conv(x))
            y = conv(xg)
            r = torch.rand_like(y)

            def step():
                conv.zero_grad(set_to_none=False)
                xg.grad = None
                conv(xg).backward(r)

            fb = median(runs, step)
            if best is None or fwd + fb < best[0] + best[1]:
                best = (fwd, fb, layout)
        print(f"{name} {best[0]:.6e} {best[1]:.6e} {best[2]}", flush=True)


if __name__ == "__main__":
    main()
