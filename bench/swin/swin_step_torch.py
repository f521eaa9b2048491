#!/usr/bin/python3
"""PyTorch baseline for bench/swin: one training step of the thesis's Swin nets (SPEC §1.2, §1.3).

SwinTransformer_cfg1 (U-Net) and SwinTransformer_wh_skipv2 (encoder-decoder) as scripts/make_golden_nets.py
defines them for the parity tests (timm-0.4.12 style, patch 2, head dim 32), train mode (DropPath on).
A step is forward, Smooth L1 loss, backward, AdamW (lr 5e-4, wd 0.05). Usage: swin_step_torch.py THREADS RUNS NET... with NET = "unet H W EMBED WINDOW BATCH"
or "ed ...", one per argument. Prints per net: "name fwd bwd opt step" in seconds (medians), on the
thread CPU clock with one thread (fair on a loaded machine) and the wall clock otherwise.
Run with Debian's /usr/bin/python3 (python3-torch 1.13)."""
import os
import statistics
import sys
import time

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from make_golden_nets import SwinED, SwinUNet  # noqa: E402  (the parity tests' references, SPEC §1.1-1.3)


def median(runs, f):
    f()
    t = []
    for _ in range(runs):
        t.append(f())
    return [statistics.median(c) for c in zip(*t)]


def main():
    threads = int(sys.argv[1])
    runs = int(sys.argv[2])
    torch.set_num_threads(threads)
    clock = time.thread_time if threads == 1 else time.perf_counter
    torch.manual_seed(0)
    for spec in sys.argv[3:]:
        kind, H, W, E, ws, B = spec.split()
        H, W, E, ws, B = map(int, (H, W, E, ws, B))
        heads = [E * 2 ** i // 32 for i in range(4)]
        net = (SwinUNet if kind == "unet" else SwinED)((H, W), 2, ws, E, heads).train()
        image = torch.rand(B, 3, H, W)
        target = torch.rand(B, 3, H, W)
        best = None
        for foreach in (False, True):  # torch 1.13's default is the per-tensor loop; keep the faster
            opt = torch.optim.AdamW(net.parameters(), lr=5e-4, weight_decay=0.05, foreach=foreach)

            def step():
                t0 = clock()
                y = net(image, 0.0)
                loss = F.smooth_l1_loss(y, target, beta=1.0)
                t1 = clock()
                opt.zero_grad(set_to_none=True)
                loss.backward()
                t2 = clock()
                opt.step()
                t3 = clock()
                return (t1 - t0, t2 - t1, t3 - t2, t3 - t0)
            r = median(runs, step)
            if best is None or r[3] < best[3]:
                best = r
        print(f"{kind}-{H}x{W}-e{E}-w{ws}-b{B}", *best, flush=True)


if __name__ == "__main__":
    main()
