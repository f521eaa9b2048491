#!/usr/bin/python3
"""PyTorch baseline for bench/layers/conv2d_bench: torch.nn.Conv2d(C, Out, K, S, P) forward and forward+backward.

Reads lines "name batch H W C Out K S P" on stdin, prints "name fwd fwdbwd fwd_cpu fwdbwd_cpu layout": the
medians of `runs` in wall seconds and in process CPU seconds (the fair clock on a loaded machine with
one thread), for the faster of NCHW and channels_last (both go through MKL-DNN when the build has it).
Usage: conv2d_torch.py threads runs. Run with /usr/bin/python3 (Debian's python3-torch)."""
import statistics
import sys
import time

import torch


def median(runs, f):
    """(wall, cpu) medians of f over `runs` calls after one warm-up call."""
    f()
    wall, cpu = [], []
    for _ in range(runs):
        a, c = time.perf_counter(), time.process_time()
        f()
        wall.append(time.perf_counter() - a)
        cpu.append(time.process_time() - c)
    return statistics.median(wall), statistics.median(cpu)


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
            if best is None or fwd[1] + fb[1] < best[2] + best[3]:
                best = (fwd[0], fb[0], fwd[1], fb[1], layout)
        print(f"{name} {best[0]:.6e} {best[1]:.6e} {best[2]:.6e} {best[3]:.6e} {best[4]}", flush=True)


if __name__ == "__main__":
    main()
