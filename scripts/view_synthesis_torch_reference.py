#!/usr/bin/python3
"""PyTorch twin of one reproduce_view_synthesis setup, to tell a training defect in parallax from scale.

The thesis's CNN (U-Net) (`U_Net`: conv blocks Conv3x3-BN-ReLU x2 of base*{1,2,4,8,16} channels with
max-pools, the direction token Linear(C+1 -> C, no bias) + LayerNorm at the bottleneck, Upsample +
Conv3x3-BN-ReLU up-convs, skips concatenated, Conv1x1 + sigmoid), trained as parallax trains it:
AdamW(lr 5e-4, wd 0.05 on weights only, betas 0.9/0.999), timm-style warmup-cosine per step
(warmup_lr 5e-7, min_lr 5e-6, not shifted), Smooth L1 (beta 1), batch 8, one direction per batch,
flip = mirror both and swap with p 0.5 (no colour jitter, no grafting). Scores PSNR
(range = max(target), torchmetrics) on the first test pairs, even pairs left -> right, in eval mode.
Written for the diagnosis of issue 15; needs Debian's python3-torch, python3-numpy and python3-pil.
  /usr/bin/python3 scripts/view_synthesis_torch_reference.py DATASET_FOLDER --pairs 1000 200 --epochs 4
"""
import argparse, json, math, os

import numpy as np
import torch
import torch.nn as nn
from PIL import Image


def block(i, o):
    return nn.Sequential(nn.Conv2d(i, o, 3, 1, 1), nn.BatchNorm2d(o), nn.ReLU(True),
                         nn.Conv2d(o, o, 3, 1, 1), nn.BatchNorm2d(o), nn.ReLU(True))


def up(i, o):
    return nn.Sequential(nn.Upsample(scale_factor=2), nn.Conv2d(i, o, 3, 1, 1), nn.BatchNorm2d(o), nn.ReLU(True))


class UNet(nn.Module):
    def __init__(self, b=16):
        super().__init__()
        c = [b, 2 * b, 4 * b, 8 * b, 16 * b]
        self.enc = nn.ModuleList([block(3, c[0])] + [block(c[k - 1], c[k]) for k in range(1, 5)])
        self.pool = nn.MaxPool2d(2)
        self.merge, self.norm = nn.Linear(c[4] + 1, c[4], bias=False), nn.LayerNorm(c[4])
        nn.init.trunc_normal_(self.merge.weight, std=0.02)
        self.ups = nn.ModuleList([up(c[k], c[k - 1]) for k in range(4, 0, -1)])
        self.convs = nn.ModuleList([block(2 * c[k - 1], c[k - 1]) for k in range(4, 0, -1)])
        self.head = nn.Conv2d(c[0], 3, 1)

    def forward(self, x, d):
        skips = []
        for k, e in enumerate(self.enc):
            x = e(x if k == 0 else self.pool(x))
            skips.append(x)
        t = x.permute(0, 2, 3, 1)
        t = torch.cat([t, torch.full_like(t[..., :1], float(d))], -1)
        x = self.norm(self.merge(t)).permute(0, 3, 1, 2)
        for u, cv, s in zip(self.ups, self.convs, reversed(skips[:-1])):
            x = cv(torch.cat([s, u(x)], 1))
        return torch.sigmoid(self.head(x))


def load(root, split, n):
    ids = sorted(os.listdir(f"{root}/{split}/left"))[:n]
    img = lambda p: np.asarray(Image.open(p).convert("RGB"), np.float32) / 255
    return (torch.tensor(np.stack([img(f"{root}/{split}/left/{i}") for i in ids])).permute(0, 3, 1, 2),
            torch.tensor(np.stack([img(f"{root}/{split}/right/{i}") for i in ids])).permute(0, 3, 1, 2))


def psnr(p, t):
    return float(10 * torch.log10(t.max() ** 2 / ((p - t) ** 2).mean()))


def main():
    a = argparse.ArgumentParser()
    a.add_argument("data"), a.add_argument("--pairs", type=int, nargs=2, default=[1000, 200])
    a.add_argument("--epochs", type=int, default=4), a.add_argument("--warmup", type=int, default=1)
    a.add_argument("--eval", type=int, default=100), a.add_argument("--seed", type=int, default=1)
    o = a.parse_args()
    torch.manual_seed(o.seed)
    (L, R), (TL, TR) = load(o.data, "train", o.pairs[0]), load(o.data, "test", o.pairs[1])
    net = UNet()
    decay = [p for n, p in net.named_parameters() if p.ndim > 1]
    rest = [p for n, p in net.named_parameters() if p.ndim <= 1]
    opt = torch.optim.AdamW([{"params": decay, "weight_decay": 0.05}, {"params": rest, "weight_decay": 0.0}], lr=5e-4)
    per_epoch = math.ceil(len(L) / 8)
    total, warm = o.epochs * per_epoch, o.warmup * per_epoch
    lr_at = lambda t: (5e-7 + t * (5e-4 - 5e-7) / warm if t < warm else 5e-6 + 0.5 * (5e-4 - 5e-6) * (1 + math.cos(math.pi * t / total)))
    g = torch.Generator().manual_seed(o.seed)
    t = 0
    for epoch in range(o.epochs):
        perm = torch.randperm(len(L), generator=g)
        net.train()
        losses = []
        for j in range(per_epoch):
            idx = perm[torch.arange(j * 8, j * 8 + 8) % len(L)]
            l, r = L[idx].clone(), R[idx].clone()
            flip = torch.rand(8, generator=g) < 0.5
            l[flip], r[flip] = r[flip].flip(-1), l[flip].flip(-1)
            d = int(torch.randint(2, (1,), generator=g))
            for pg in opt.param_groups:
                pg["lr"] = lr_at(t)
            pred = net(l if d == 0 else r, d)
            loss = nn.functional.smooth_l1_loss(pred, r if d == 0 else l)
            opt.zero_grad(), loss.backward(), opt.step()
            losses.append(float(loss))
            t += 1
        net.eval()
        with torch.no_grad():
            ps = [psnr(net(TL[k:k + 1] if k % 2 == 0 else TR[k:k + 1], k % 2)[0], (TR if k % 2 == 0 else TL)[k]) for k in range(min(o.eval, len(TL)))]
            copy = [psnr((TL if k % 2 == 0 else TR)[k], (TR if k % 2 == 0 else TL)[k]) for k in range(min(o.eval, len(TL)))]
        print(json.dumps({"epoch": epoch + 1, "train_loss": sum(losses) / len(losses), "test_psnr": sum(ps) / len(ps),
                          "copy_psnr": sum(copy) / len(copy), "images": len(ps)}), flush=True)


if __name__ == "__main__":
    main()
