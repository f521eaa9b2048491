#!/usr/bin/python3
"""PyTorch baseline for bench/attention: the thesis code's WindowAttention (timm-style Swin) per stage shape.

Reads lines "name H W C heads window shift batch" on stdin, prints "name fwd_seconds fwdbwd_seconds"
(median of runs; thread CPU time with one thread, wall time otherwise). Run with /usr/bin/python3
(Debian's python3-torch)."""
import os, sys, time, statistics
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from make_golden_nets import WindowAttention  # noqa: E402  (the parity tests' reference)


def block_attention(attn, x, H, W, ws, shift, mask):
    B, L, C = x.shape
    x = x.view(B, H, W, C)
    if shift:
        x = torch.roll(x, (-shift, -shift), (1, 2))
    w = x.view(B, H // ws, ws, W // ws, ws, C).permute(0, 1, 3, 2, 4, 5).reshape(-1, ws * ws, C)
    w = attn(w, mask)
    x = w.view(B, H // ws, W // ws, ws, ws, C).permute(0, 1, 3, 2, 4, 5).reshape(B, H, W, C)
    if shift:
        x = torch.roll(x, (shift, shift), (1, 2))
    return x.reshape(B, L, C)


def make_mask(H, W, ws, shift):
    if not shift:
        return None
    img = torch.zeros(1, H, W, 1)
    cnt = 0
    for h in (slice(0, -ws), slice(-ws, -shift), slice(-shift, None)):
        for w in (slice(0, -ws), slice(-ws, -shift), slice(-shift, None)):
            img[:, h, w, :] = cnt
            cnt += 1
    m = img.view(1, H // ws, ws, W // ws, ws, 1).permute(0, 1, 3, 2, 4, 5).reshape(-1, ws * ws)
    m = m.unsqueeze(1) - m.unsqueeze(2)
    return m.masked_fill(m != 0, -100.0).masked_fill(m == 0, 0.0)


clock = time.perf_counter


def median(runs, f):
    f()
    t = []
    for _ in range(runs):
        a = clock()
        f()
        t.append(clock() - a)
    return statistics.median(t)


def main():
    global clock
    threads = int(sys.argv[1]) if len(sys.argv) > 1 else 1
    torch.set_num_threads(threads)
    if threads == 1:
        clock = time.thread_time
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    for line in sys.stdin:
        if not line.strip():
            continue
        fields = line.split()
        name = " ".join(fields[:-7])  # names may hold spaces; the last 7 fields are numbers
        H, W, C, heads, ws, shift, B = map(int, fields[-7:])
        attn = WindowAttention(C, ws, heads)
        mask = make_mask(H, W, ws, shift)
        x = torch.randn(B, H * W, C, requires_grad=True)
        with torch.no_grad():
            fwd = median(runs, lambda: block_attention(attn, x, H, W, ws, shift, mask))

        def step():
            y = block_attention(attn, x, H, W, ws, shift, mask)
            y.backward(torch.ones_like(y))
        fb = median(runs, step)
        print(name, fwd, fb, flush=True)


if __name__ == "__main__":
    main()
