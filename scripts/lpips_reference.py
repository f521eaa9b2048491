"""Shared pieces of the LPIPS scripts: the lpips 0.1.4 network in plain torch, a safetensors writer,
and the hash-based weights that tests/vision/lpips_test.cpp rebuilds bit for bit.

Network (lpips.LPIPS(net='vgg', version='0.1') with torchmetrics' normalize=True): ScalingLayer,
vgg16().features cut into slices [0,4) [4,9) [9,16) [16,23) [23,30), unit-normalised features
(eps 1e-10), squared difference, 1x1 lin convs without bias, spatial mean, sum over the 5 layers.
"""
import json
import struct

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

VGG_CONVS = [(0, 3, 64), (2, 64, 64), (5, 64, 128), (7, 128, 128), (10, 128, 256), (12, 256, 256), (14, 256, 256),
             (17, 256, 512), (19, 512, 512), (21, 512, 512), (24, 512, 512), (26, 512, 512), (28, 512, 512)]
SLICES = [(1, 0, 4), (2, 4, 9), (3, 9, 16), (4, 16, 23), (5, 23, 30)]
LIN_CHANNELS = [64, 128, 256, 512, 512]


def slice_of(index):
    for k, a, b in SLICES:
        if a <= index < b:
            return k
    raise ValueError(index)


def state_dict_names():
    """(name, torch shape) of every LPIPS tensor, with the lpips module's state_dict names."""
    out = []
    for idx, cin, cout in VGG_CONVS:
        k = slice_of(idx)
        out.append((f"net.slice{k}.{idx}.weight", (cout, cin, 3, 3)))
        out.append((f"net.slice{k}.{idx}.bias", (cout,)))
    for i, c in enumerate(LIN_CHANNELS):
        out.append((f"lin{i}.model.1.weight", (1, c, 1, 1)))
    return out


def fnv1a(name):
    h = 0x811C9DC5
    for ch in name.encode():
        h = ((h ^ ch) * 0x01000193) & 0xFFFFFFFF
    return h


def hash_weights(name, shape):
    """Deterministic 'random' float32 weights: an integer hash of (name, flat index) in torch layout."""
    n = int(np.prod(shape))
    i = np.arange(n, dtype=np.uint64)
    h = (i * np.uint64(2654435761) + np.uint64(fnv1a(name))) & np.uint64(0xFFFFFFFF)
    h ^= h >> np.uint64(15)
    h = (h * np.uint64(2246822519)) & np.uint64(0xFFFFFFFF)
    h ^= h >> np.uint64(13)
    u = h.astype(np.float64) / 4294967296.0
    if name.startswith("lin"):
        w = 0.1 * u
    elif name.endswith(".bias"):
        w = 0.1 * (2 * u - 1)
    else:
        fan_in = n // shape[0]
        w = np.sqrt(6.0 / fan_in) * (2 * u - 1)
    return w.astype(np.float32).reshape(shape)


class Lpips(nn.Module):
    def __init__(self, tensors):
        super().__init__()
        self.register_buffer("shift", torch.tensor([-.030, -.088, -.188]).view(1, 3, 1, 1))
        self.register_buffer("scale", torch.tensor([.458, .448, .450]).view(1, 3, 1, 1))
        self.t = {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in tensors.items()}

    def features(self, x):
        x = (2 * x - 1 - self.shift) / self.scale
        feats = []
        for k, a, b in SLICES:
            for idx in range(a, b):
                conv = [c for c in VGG_CONVS if c[0] == idx]
                if conv:
                    x = F.conv2d(x, self.t[f"net.slice{k}.{idx}.weight"], self.t[f"net.slice{k}.{idx}.bias"], padding=1)
                elif idx in (4, 9, 16, 23):
                    x = F.max_pool2d(x, 2, 2)
                else:
                    x = F.relu(x)
            feats.append(x)
        return feats

    def forward(self, x0, x1):
        total = 0
        for i, (f0, f1) in enumerate(zip(self.features(x0), self.features(x1))):
            n0 = f0 / (torch.sqrt(torch.sum(f0 ** 2, dim=1, keepdim=True)) + 1e-10)
            n1 = f1 / (torch.sqrt(torch.sum(f1 ** 2, dim=1, keepdim=True)) + 1e-10)
            d = F.conv2d((n0 - n1) ** 2, self.t[f"lin{i}.model.1.weight"])
            total = total + d.mean(dim=(2, 3), keepdim=True)
        return total.flatten()


def write_safetensors(path, tensors, metadata=None):
    """tensors: name -> float32 numpy array (torch layout)."""
    header, blobs, offset = {}, [], 0
    for name in sorted(tensors):
        a = np.ascontiguousarray(tensors[name], dtype="<f4")
        header[name] = {"dtype": "F32", "shape": list(a.shape), "data_offsets": [offset, offset + a.nbytes]}
        blobs.append(a.tobytes())
        offset += a.nbytes
    if metadata:
        header["__metadata__"] = metadata
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)
