#!/usr/bin/python3
"""Golden PSNR/SSIM values for tests/vision/{psnr,ssim}_test.cpp.

Writes tests/data/vision_metrics_golden.json: a few tiny images (target = 8-bit, prediction = float32,
as the thesis compares a sigmoid output with a [0,1] image) and the metrics computed two independent
ways, which must agree before anything is written:
  * a torch re-implementation of torchmetrics 0.11.4 (PeakSignalNoiseRatio with its state starting at 0,
    StructuralSimilarityIndexMeasure: reflect pad 5, 11x11 Gaussian sigma 1.5, crop 5, mean), SPEC §3.1;
  * scikit-image (peak_signal_noise_ratio, structural_similarity with Gaussian weights).
Run: /usr/bin/python3 scripts/make_golden_metrics.py   (python3-torch, python3-skimage from Debian)
"""
import json
import os

import numpy as np
import torch
import torch.nn.functional as F
from skimage.metrics import peak_signal_noise_ratio, structural_similarity


def tm_psnr(pred, target):
    # torchmetrics 0.11.4 PeakSignalNoiseRatio(): min/max target states start at 0, base 10.
    data_range = torch.maximum(target.max(), torch.tensor(0.0)) - torch.minimum(target.min(), torch.tensor(0.0))
    mse = torch.sum((pred - target) ** 2) / target.numel()
    return float(10 * torch.log10(data_range ** 2 / mse))


def tm_gaussian(size, sigma):
    dist = torch.arange((1 - size) / 2, (1 + size) / 2, 1, dtype=torch.float32)
    g = torch.exp(-torch.pow(dist / sigma, 2) / 2)
    return (g / g.sum()).unsqueeze(0)


def tm_ssim(pred, target, sigma=1.5, k1=0.01, k2=0.03):
    # pred, target: (1, C, H, W) float32, as torchmetrics' _ssim_update.
    data_range = max(pred.max() - pred.min(), target.max() - target.min())
    c1, c2 = (k1 * data_range) ** 2, (k2 * data_range) ** 2
    channel = pred.size(1)
    ks = int(3.5 * sigma + 0.5) * 2 + 1
    pad = (ks - 1) // 2
    pred = F.pad(pred, (pad, pad, pad, pad), mode="reflect")
    target = F.pad(target, (pad, pad, pad, pad), mode="reflect")
    g = tm_gaussian(ks, sigma)
    kernel = torch.matmul(g.t(), g).expand(channel, 1, ks, ks)
    inputs = torch.cat((pred, target, pred * pred, target * target, pred * target))
    out = F.conv2d(inputs, kernel, groups=channel).split(pred.shape[0])
    mu_p2, mu_t2, mu_pt = out[0].pow(2), out[1].pow(2), out[0] * out[1]
    s_p, s_t, s_pt = out[2] - mu_p2, out[3] - mu_t2, out[4] - mu_pt
    ssim_map = ((2 * mu_pt + c1) * (2 * s_pt + c2)) / ((mu_p2 + mu_t2 + c1) * (s_p + s_t + c2))
    return float(ssim_map[..., pad:-pad, pad:-pad].reshape(1, -1).mean())


def make_case(rng, name, h, w, c, noise, blur, gain):
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    base = 0.5 + 0.3 * np.sin(xx / 3.0 + 0.5 * yy / 2.0)[..., None] * np.linspace(0.6, 1.0, c)[None, None, :]
    base = base + 0.15 * rng.standard_normal((h, w, c))
    base[h // 4: h // 2, w // 3: 2 * w // 3, :] = 0.9  # a flat patch
    target = np.clip(np.round(base * 255), 0, 255).astype(np.uint8)
    t = target.astype(np.float32) / 255
    p = t.copy()
    if blur:
        p = (p + np.roll(p, 1, axis=1) + np.roll(p, 1, axis=0)) / 3
    p = gain * p + noise * rng.standard_normal(p.shape).astype(np.float32)
    p = np.clip(p, -0.1 if gain > 1 else 0.0, 1.2 if gain > 1 else 1.0)
    # Stored as integers q with pred = float32(q) / 50000: one correctly rounded float division,
    # so C++ rebuilds exactly these float32 values (and the file stays small).
    q = np.round(p * 50000).astype(np.int64)
    p = q.astype(np.float32) / np.float32(50000)

    pt = torch.from_numpy(p).permute(2, 0, 1)[None].contiguous()
    tt = torch.from_numpy(t).permute(2, 0, 1)[None].contiguous()
    psnr_t, ssim_t = tm_psnr(pt, tt), tm_ssim(pt, tt)

    dr_psnr = float(max(t.max(), 0) - min(t.min(), 0))
    psnr_s = peak_signal_noise_ratio(t.astype(np.float64), p.astype(np.float64), data_range=dr_psnr)
    dr_ssim = float(max(p.max() - p.min(), t.max() - t.min()))
    ssim_s = structural_similarity(t.astype(np.float64), p.astype(np.float64), data_range=dr_ssim, channel_axis=2,
                                   gaussian_weights=True, sigma=1.5, use_sample_covariance=False)
    assert abs(psnr_t - psnr_s) < 1e-4, (name, psnr_t, psnr_s)
    assert abs(ssim_t - ssim_s) < 1e-5, (name, ssim_t, ssim_s)
    print(f"{name}: PSNR torch {psnr_t:.6f} skimage {psnr_s:.6f}; SSIM torch {ssim_t:.7f} skimage {ssim_s:.7f}")
    return {"name": name, "height": h, "width": w, "channels": c,
            "target_u8": target.reshape(-1).tolist(),                    # (H, W, C) row-major
            "pred_q50000": q.reshape(-1).tolist(),
            "psnr": psnr_s, "ssim": ssim_s, "psnr_torch": psnr_t, "ssim_torch": ssim_t}


def main():
    rng = np.random.default_rng(20230618)
    cases = [make_case(rng, "rgb_noise", 20, 24, 3, 0.05, False, 1.0),
             make_case(rng, "rgb_blur", 16, 21, 3, 0.01, True, 1.0),
             make_case(rng, "grey_wide_range", 14, 17, 1, 0.03, False, 1.15)]  # pred range > target range
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "vision_metrics_golden.json")
    with open(out, "w") as f:
        json.dump({"generator": "scripts/make_golden_metrics.py", "cases": cases}, f)
    print("wrote", os.path.normpath(out), os.path.getsize(out), "bytes")


if __name__ == "__main__":
    main()
