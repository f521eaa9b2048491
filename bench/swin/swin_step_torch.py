#!/usr/bin/python3
"""PyTorch baseline for bench/swin: one training step of the thesis's Swin nets (SPEC §1.2, §1.3).

SwinTransformer_cfg1 (U-Net) and SwinTransformer_wh_skipv2 (encoder-decoder) written from SPEC §1.1-1.3,
timm-0.4.12 style, train mode (DropPath on). A step is forward, Smooth L1 loss, backward, AdamW
(lr 5e-4, wd 0.05). Usage: swin_step_torch.py THREADS RUNS NET... with NET = "unet H W EMBED WINDOW BATCH"
or "ed ...", one per argument. Prints per net: "name fwd bwd opt step" in seconds (medians), on the
thread CPU clock with one thread (fair on a loaded machine) and the wall clock otherwise.
Run with Debian's /usr/bin/python3 (python3-torch 1.13)."""
import statistics
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


class DropPath(nn.Module):
    def __init__(self, p):
        super().__init__()
        self.p = p

    def forward(self, x):
        if self.p == 0.0 or not self.training:
            return x
        keep = 1 - self.p
        mask = (keep + torch.rand((x.shape[0],) + (1,) * (x.ndim - 1), dtype=x.dtype)).floor_()
        return x.div(keep) * mask


class WindowAttention(nn.Module):
    def __init__(self, dim, ws, heads):
        super().__init__()
        self.ws, self.heads = ws, heads
        self.scale = (dim // heads) ** -0.5
        self.relative_position_bias_table = nn.Parameter(torch.randn((2 * ws - 1) ** 2, heads) * 0.02)
        coords = torch.stack(torch.meshgrid(torch.arange(ws), torch.arange(ws), indexing="ij")).flatten(1)
        rel = (coords[:, :, None] - coords[:, None, :]).permute(1, 2, 0).contiguous()
        rel[:, :, 0] += ws - 1
        rel[:, :, 1] += ws - 1
        rel[:, :, 0] *= 2 * ws - 1
        self.register_buffer("relative_position_index", rel.sum(-1))
        self.qkv = nn.Linear(dim, dim * 3)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x, mask):
        B_, N, C = x.shape
        qkv = self.qkv(x).reshape(B_, N, 3, self.heads, C // self.heads).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0] * self.scale, qkv[1], qkv[2]
        attn = q @ k.transpose(-2, -1)
        bias = self.relative_position_bias_table[self.relative_position_index.view(-1)].view(N, N, -1).permute(2, 0, 1)
        attn = attn + bias.unsqueeze(0)
        if mask is not None:
            nW = mask.shape[0]
            attn = attn.view(B_ // nW, nW, self.heads, N, N) + mask.unsqueeze(1).unsqueeze(0)
            attn = attn.view(-1, self.heads, N, N)
        attn = attn.softmax(-1)
        x = (attn @ v).transpose(1, 2).reshape(B_, N, C)
        return self.proj(x)


class SwinBlock(nn.Module):
    def __init__(self, dim, res, heads, ws, shift, dp):
        super().__init__()
        if min(res) <= ws:
            shift, ws = 0, min(res)
        self.res, self.ws, self.shift = res, ws, shift
        self.norm1 = nn.LayerNorm(dim)
        self.attn = WindowAttention(dim, ws, heads)
        self.drop_path = DropPath(dp)
        self.norm2 = nn.LayerNorm(dim)
        self.mlp = nn.Sequential(nn.Linear(dim, 4 * dim), nn.GELU(), nn.Linear(4 * dim, dim))
        mask = None
        if shift:
            H, W = res
            img = torch.zeros(1, H, W, 1)
            cnt = 0
            for h in (slice(0, -ws), slice(-ws, -shift), slice(-shift, None)):
                for w in (slice(0, -ws), slice(-ws, -shift), slice(-shift, None)):
                    img[:, h, w, :] = cnt
                    cnt += 1
            m = img.view(1, H // ws, ws, W // ws, ws, 1).permute(0, 1, 3, 2, 4, 5).reshape(-1, ws * ws)
            m = m.unsqueeze(1) - m.unsqueeze(2)
            mask = m.masked_fill(m != 0, -100.0).masked_fill(m == 0, 0.0)
        self.register_buffer("attn_mask", mask)

    def forward(self, x):
        H, W = self.res
        B, L, C = x.shape
        ws, s = self.ws, self.shift
        h = self.norm1(x).view(B, H, W, C)
        if s:
            h = torch.roll(h, (-s, -s), (1, 2))
        w = h.view(B, H // ws, ws, W // ws, ws, C).permute(0, 1, 3, 2, 4, 5).reshape(-1, ws * ws, C)
        w = self.attn(w, self.attn_mask)
        h = w.view(B, H // ws, W // ws, ws, ws, C).permute(0, 1, 3, 2, 4, 5).reshape(B, H, W, C)
        if s:
            h = torch.roll(h, (s, s), (1, 2))
        x = x + self.drop_path(h.reshape(B, L, C))
        return x + self.drop_path(self.mlp(self.norm2(x)))


class PatchMerging(nn.Module):
    def __init__(self, res, dim):
        super().__init__()
        self.res = res
        self.norm = nn.LayerNorm(4 * dim)
        self.reduction = nn.Linear(4 * dim, 2 * dim, bias=False)

    def forward(self, x):
        H, W = self.res
        B, L, C = x.shape
        x = x.view(B, H, W, C)
        x = torch.cat([x[:, 0::2, 0::2], x[:, 1::2, 0::2], x[:, 0::2, 1::2], x[:, 1::2, 1::2]], -1).view(B, -1, 4 * C)
        return self.reduction(self.norm(x))


class PatchExpand(nn.Module):
    def __init__(self, res, dim, scale, out):
        super().__init__()
        self.res, self.scale, self.out = res, scale, out
        self.expand = nn.Linear(dim, scale * scale * out, bias=False)
        self.norm = nn.LayerNorm(out)

    def forward(self, x):
        H, W = self.res
        B = x.shape[0]
        s, c = self.scale, self.out
        x = self.expand(x).view(B, H, W, s, s, c).permute(0, 1, 3, 2, 4, 5).reshape(B, H * s * W * s, c)
        return self.norm(x)


class SwinNet(nn.Module):
    def __init__(self, H, W, E, ws, skips, patch=2, depths=(2, 2, 2, 2), heads=None, dpr_max=0.1):
        super().__init__()
        heads = heads or [E * 2 ** i // 32 for i in range(4)]
        self.skips, self.H, self.W, self.E, self.patch = skips, H, W, E, patch
        dpr = torch.linspace(0, dpr_max, sum(depths)).tolist()
        self.patch_embed = nn.Conv2d(3, E, patch, patch)
        self.embed_norm = nn.LayerNorm(E)
        res = [(H // patch >> i, W // patch >> i) for i in range(4)]

        def stage(i):
            d = E * 2 ** i
            return nn.Sequential(*[SwinBlock(d, res[i], heads[i], ws, 0 if j % 2 == 0 else ws // 2, dpr[sum(depths[:i]) + j])
                                   for j in range(depths[i])])
        self.layers = nn.ModuleList([stage(i) for i in range(4)])
        self.merges = nn.ModuleList([PatchMerging(res[i], E * 2 ** i) for i in range(3)])
        self.norm = nn.LayerNorm(8 * E)
        self.merge = nn.Linear(8 * E + 1, 8 * E, bias=False)
        self.merge_norm = nn.LayerNorm(8 * E)
        self.up0 = PatchExpand(res[3], 8 * E, 2, 4 * E)
        self.dec = nn.ModuleList([stage(2), stage(1), stage(0)])
        self.ups = nn.ModuleList([PatchExpand(res[2], 4 * E, 2, 2 * E), PatchExpand(res[1], 2 * E, 2, E)])
        if skips:
            self.cat = nn.ModuleList([nn.Linear(2 * E * 2 ** i, E * 2 ** i) for i in (2, 1, 0)])
            self.up_linear = nn.Linear(6, 3)
        self.norm_up = nn.LayerNorm(E)
        self.final = PatchExpand(res[0], E, patch, E)
        self.output = nn.Conv2d(E, 3, 1, bias=False)

    def forward(self, image, direction):
        B = image.shape[0]
        x = self.embed_norm(self.patch_embed(image).flatten(2).transpose(1, 2))
        skip = []
        for i in range(4):
            skip.append(x)
            x = self.layers[i](x)
            if i < 3:
                x = self.merges[i](x)
        x = self.norm(x)
        x = torch.cat([x, torch.ones(B, x.shape[1], 1) * direction], -1)
        x = self.merge_norm(self.merge(x))
        x = self.up0(x)
        for k in range(3):
            if self.skips:
                x = self.cat[k](torch.cat([x, skip[2 - k]], -1))
            x = self.dec[k](x)
            if k < 2:
                x = self.ups[k](x)
        x = self.final(self.norm_up(x)).view(B, self.H, self.W, self.E).permute(0, 3, 1, 2)
        x = self.output(x)
        if self.skips:
            x = self.up_linear(torch.cat([x.permute(0, 2, 3, 1), image.permute(0, 2, 3, 1)], -1)).permute(0, 3, 1, 2)
        return torch.sigmoid(x)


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
        net = SwinNet(H, W, E, ws, kind == "unet").train()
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
