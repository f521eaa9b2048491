#!/usr/bin/python3
"""PyTorch baseline for bench/train_step: one view-synthesis net, training step and inference, in this process.

    train_step_torch.py NET PRESET H W THREADS TRAIN_RUNS INFER_RUNS [WINDOW]

NET is swin_unet | swin_ed | cnn_unet | cnn_ed, PRESET cpu | paper (Swin embed 32 / 96, CNN base 16 / 56).
The nets are the PyTorch references of scripts/make_golden_nets.py (written from SPEC §1). Prints one line
"train_ms infer1_ms infer8_ms peak_rss_kb base_rss_kb fwd8_gflop": the median milliseconds of a training step at
batch 8 (train mode, forward, Smooth L1, backward, AdamW with the decay / no-decay groups of SPEC §2,
zero_grad), of an inference forward (eval mode, no_grad) at batch 1 and 8, this process's peak RSS
(getrusage), its RSS before the net was built, and the GFLOP of one forward pass at batch 8 as PyTorch's
profiler counts them (convolutions and matrix products; elementwise work left out), measured after the
timings so the profiler cannot slow them. Run it in a fresh process per net (the C++ bench
does), with /usr/bin/python3 (Debian's python3-torch 1.13)."""
import os
import resource
import statistics
import sys
import time

import torch
import torch.nn.functional as F
import torch.profiler

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from make_golden_nets import SwinED, SwinUNet, UNet, UNetNoSkip  # noqa: E402


def rss_kb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def make(net, preset, H, W, window):
    paper = preset == "paper"
    if net.startswith("swin"):
        cls = SwinUNet if net == "swin_unet" else SwinED
        embed, heads = (96, (3, 6, 12, 24)) if paper else (32, (1, 2, 4, 8))
        return cls((H, W), 2, window, embed, heads)
    cls = UNet if net == "cnn_unet" else UNetNoSkip
    return cls(56 if paper else 16)


def median_ms(runs, f):
    f()  # warm-up: allocations, OpenMP team, caches
    t = []
    for _ in range(runs):
        a = time.perf_counter()
        f()
        t.append(time.perf_counter() - a)
    return 1e3 * statistics.median(t)


def forward_gflop(model, x):
    """GFLOP of one inference forward, from torch.profiler's formulas (conv2d, mm, addmm, bmm: 2 per multiply-add)."""
    with torch.no_grad(), torch.profiler.profile(with_flops=True) as prof:
        model(x, 0)
    products = ("aten::conv2d", "aten::mm", "aten::addmm", "aten::bmm", "aten::baddbmm")
    return sum(e.flops for e in prof.key_averages() if e.key in products) * 1e-9


def main():
    net, preset, H, W, threads, train_runs, infer_runs = sys.argv[1], sys.argv[2], *map(int, sys.argv[3:8])
    window = int(sys.argv[8]) if len(sys.argv) > 8 else 8
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    base = rss_kb()
    model = make(net, preset, H, W, window)
    decay = [p for n, p in model.named_parameters() if not (p.ndim == 1 or n.endswith(".bias"))]
    no_decay = [p for n, p in model.named_parameters() if p.ndim == 1 or n.endswith(".bias")]
    opt = torch.optim.AdamW([{"params": decay}, {"params": no_decay, "weight_decay": 0.0}], lr=5e-4, eps=1e-8,
                            weight_decay=0.05)
    x8, t8 = torch.rand(8, 3, H, W), torch.rand(8, 3, H, W)
    x1 = torch.rand(1, 3, H, W)
    step = [0]

    def train():
        model.train()
        y = model(x8, step[0] % 2)
        loss = F.smooth_l1_loss(y, t8, beta=1.0)
        opt.zero_grad()
        loss.backward()
        opt.step()
        step[0] += 1

    train_ms = median_ms(train_runs, train)
    model.eval()
    with torch.no_grad():
        infer1 = median_ms(infer_runs, lambda: model(x1, 0))
        infer8 = median_ms(infer_runs, lambda: model(x8, 0))
    peak = rss_kb()
    print(f"{train_ms:.3f} {infer1:.3f} {infer8:.3f} {peak} {base} {forward_gflop(model, x8)}", flush=True)


if __name__ == "__main__":
    main()
