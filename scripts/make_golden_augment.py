#!/usr/bin/python3
"""Golden colour-jitter values for tests/vision/augment_test.cpp.

torchvision is not installed here, so this transcribes torchvision 0.15's tensor ColorJitter
(transforms/functional_tensor.py: _blend, rgb_to_grayscale, adjust_brightness, adjust_contrast,
adjust_saturation, _rgb2hsv, _hsv2rgb, adjust_hue) in torch, vectorised as torchvision writes it, and
applies fixed (order, factors) draws to small float32 images. Writes tests/data/vision_augment_golden.json.
Run: /usr/bin/python3 scripts/make_golden_augment.py
"""
import json
import os

import torch


def _blend(img1, img2, ratio):
    return (ratio * img1 + (1.0 - ratio) * img2).clamp(0, 1.0).to(img1.dtype)


def rgb_to_grayscale(img):
    r, g, b = img.unbind(dim=-3)
    return (0.2989 * r + 0.587 * g + 0.114 * b).to(img.dtype).unsqueeze(dim=-3)


def adjust_brightness(img, f):
    return _blend(img, torch.zeros_like(img), f)


def adjust_contrast(img, f):
    mean = torch.mean(rgb_to_grayscale(img), dim=(-3, -2, -1), keepdim=True)
    return _blend(img, mean, f)


def adjust_saturation(img, f):
    return _blend(img, rgb_to_grayscale(img), f)


def _rgb2hsv(img):
    r, g, b = img.unbind(dim=-3)
    maxc = torch.max(img, dim=-3).values
    minc = torch.min(img, dim=-3).values
    eqc = maxc == minc
    cr = maxc - minc
    ones = torch.ones_like(maxc)
    s = cr / torch.where(eqc, ones, maxc)
    cr_divisor = torch.where(eqc, ones, cr)
    rc = (maxc - r) / cr_divisor
    gc = (maxc - g) / cr_divisor
    bc = (maxc - b) / cr_divisor
    hr = (maxc == r) * (bc - gc)
    hg = ((maxc == g) & (maxc != r)) * (2.0 + rc - bc)
    hb = ((maxc != g) & (maxc != r)) * (4.0 + gc - rc)
    h = hr + hg + hb
    h = torch.fmod((h / 6.0 + 1.0), 1.0)
    return torch.stack((h, s, maxc), dim=-3)


def _hsv2rgb(img):
    h, s, v = img.unbind(dim=-3)
    i = torch.floor(h * 6.0)
    f = (h * 6.0) - i
    i = i.to(dtype=torch.int32)
    p = torch.clamp((v * (1.0 - s)), 0.0, 1.0)
    q = torch.clamp((v * (1.0 - s * f)), 0.0, 1.0)
    t = torch.clamp((v * (1.0 - s * (1.0 - f))), 0.0, 1.0)
    i = i % 6
    mask = i.unsqueeze(dim=-3) == torch.arange(6, device=i.device).view(-1, 1, 1)
    a1 = torch.stack((v, q, p, p, t, v), dim=-3)
    a2 = torch.stack((t, v, v, q, p, p), dim=-3)
    a3 = torch.stack((p, p, t, v, v, q), dim=-3)
    a4 = torch.stack((a1, a2, a3), dim=-4)
    return torch.einsum("...ijk, ...xijk -> ...xjk", mask.to(dtype=img.dtype), a4)


def adjust_hue(img, f):
    if f == 0:
        return img
    img = _rgb2hsv(img)
    h, s, v = img.unbind(dim=-3)
    h = (h + f) % 1.0
    return _hsv2rgb(torch.stack((h, s, v), dim=-3))


def jitter(img, order, b, c, s, h):
    fns = [lambda x: adjust_brightness(x, b), lambda x: adjust_contrast(x, c),
           lambda x: adjust_saturation(x, s), lambda x: adjust_hue(x, h)]
    for k in order:
        img = fns[k](img)
    return img


def main():
    g = torch.Generator().manual_seed(7)
    H, W = 5, 6
    img = torch.rand(3, H, W, generator=g)
    # Edge cases: grey pixels (eqc), pure primaries, black, white, and values the brightness clamps.
    img[:, 0, 0] = torch.tensor([0.5, 0.5, 0.5])
    img[:, 0, 1] = torch.tensor([1.0, 0.0, 0.0])
    img[:, 0, 2] = torch.tensor([0.0, 1.0, 0.0])
    img[:, 0, 3] = torch.tensor([0.0, 0.0, 1.0])
    img[:, 0, 4] = torch.tensor([0.0, 0.0, 0.0])
    img[:, 0, 5] = torch.tensor([1.0, 1.0, 1.0])
    img[:, 1, 0] = torch.tensor([0.95, 0.9, 0.2])
    img[:, 1, 1] = torch.tensor([0.3, 0.9, 0.9])
    cases = [
        ([0, 1, 2, 3], 1.1, 0.9, 1.15, 0.05),
        ([3, 2, 1, 0], 0.85, 1.2, 0.8, -0.1),
        ([2, 0, 3, 1], 1.2, 0.8, 1.2, 0.099),
        ([1, 3, 0, 2], 0.8, 1.05, 0.95, -0.07),
        ([0, 1, 2, 3], 1.0, 1.0, 1.0, 0.0),
        ([3, 0, 1, 2], 1.0, 1.0, 1.0, 0.5),
    ]
    out = {"height": H, "width": W,
           "image_hwc": img.permute(1, 2, 0).reshape(-1).tolist(), "cases": []}
    for order, b, c, s, h in cases:
        # Factors as float32, as the C++ side stores them.
        b32, c32, s32, h32 = (float(torch.tensor(x, dtype=torch.float32)) for x in (b, c, s, h))
        y = jitter(img.clone(), order, b32, c32, s32, h32)
        out["cases"].append({"order": order, "brightness": b32, "contrast": c32, "saturation": s32, "hue": h32,
                             "expected_hwc": y.permute(1, 2, 0).reshape(-1).tolist()})
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "vision_augment_golden.json")
    with open(path + ".tmp", "w") as f:
        json.dump(out, f)
    os.replace(path + ".tmp", path)
    print("wrote", os.path.normpath(path))


if __name__ == "__main__":
    main()
