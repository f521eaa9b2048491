#!/usr/bin/python3
"""PyTorch baseline for bench/optim: torch.optim.AdamW.step() on the same parameter sizes.

Reads lines "name threads runs size size ..." on stdin and prints "name single_s foreach_s" (median
seconds per step, single-tensor and foreach implementations). Run with /usr/bin/python3 (python3-torch)."""
import statistics
import sys
import time

import torch


def median_step(sizes, foreach, runs):
    g = torch.Generator().manual_seed(0)
    params = [torch.nn.Parameter(torch.randn(n, generator=g)) for n in sizes]
    for p in params:
        p.grad = torch.randn(p.shape, generator=g)
    opt = torch.optim.AdamW(params, lr=1e-3, weight_decay=0.05, foreach=foreach)
    opt.step()
    times = []
    for _ in range(runs):
        a = time.perf_counter()
        opt.step()
        times.append(time.perf_counter() - a)
    return statistics.median(times)


for line in sys.stdin:
    f = line.split()
    if len(f) < 4:
        continue
    name, threads, runs, sizes = f[0], int(f[1]), int(f[2]), [int(v) for v in f[3:]]
    torch.set_num_threads(threads)
    print(name, median_step(sizes, False, runs), median_step(sizes, True, runs), flush=True)
