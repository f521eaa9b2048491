#!/usr/bin/env python3
"""Golden safetensors file for tests/io/safetensors_test.cpp, written from a PyTorch state_dict.

The `safetensors` package is not installed here, so the format is written by hand (struct + json):
8-byte little-endian header length, JSON header, raw little-endian data. The model is
  conv = nn.Conv2d(2, 3, 3)     conv.weight (3, 2, 3, 3) OIHW, conv.bias (3)
  fc   = nn.Linear(4, 2)        fc.weight (2, 4), fc.bias (2)
  bn   = nn.BatchNorm1d(2)      bn.running_mean, bn.running_var (F32), bn.num_batches_tracked (I64, a scalar)
with values set by formulas the C++ test recomputes:
  conv.weight[o, i, h, w] = 1000 o + 100 i + 10 h + w     conv.bias[o] = -o
  fc.weight[o, i] = 0.5 (4 o + i)                          fc.bias[o] = 0.25 + o
  bn.running_mean[c] = c + 1, bn.running_var[c] = 2 (c + 1), bn.num_batches_tracked = 7
plus "extra.f64" = torch.arange(6, dtype=float64).reshape(2, 3) / 8.

Run with the system interpreter that has python3-torch: `/usr/bin/python3 scripts/make_golden_safetensors.py`.
`make_golden_safetensors.py --check FILE` reads a file written by parallax and prints its tensors
as torch tensors (the interop check in the other direction).
"""
import json
import os
import struct
import sys

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "tests", "data", "golden_torch.safetensors")

DTYPES = {torch.float32: "F32", torch.float64: "F64", torch.int64: "I64", torch.int32: "I32"}
TORCH = {v: k for k, v in DTYPES.items()}


def write(path, tensors, metadata):
    header, blobs, offset = {}, [], 0
    if metadata:
        header["__metadata__"] = metadata
    for name in sorted(tensors):
        t = tensors[name].contiguous()
        raw = t.numpy().astype(t.numpy().dtype.newbyteorder("<")).tobytes()
        header[name] = {"dtype": DTYPES[t.dtype], "shape": list(t.shape), "data_offsets": [offset, offset + len(raw)]}
        blobs.append(raw)
        offset += len(raw)
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for b in blobs:
            f.write(b)


def read(path):
    data = open(path, "rb").read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + n])
    meta = header.pop("__metadata__", {})
    body = data[8 + n:]
    out = {}
    for name, e in header.items():
        b, end = e["data_offsets"]
        t = torch.frombuffer(bytearray(body[b:end]), dtype=TORCH[e["dtype"]]) if end > b else torch.empty(0, dtype=TORCH[e["dtype"]])
        out[name] = t.reshape(e["shape"])
    return out, meta


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--check":
        tensors, meta = read(sys.argv[2])
        print("metadata", meta)
        for name, t in sorted(tensors.items()):
            print(name, t.dtype, tuple(t.shape), t.flatten().tolist())
        return
    model = torch.nn.ModuleDict({"conv": torch.nn.Conv2d(2, 3, 3), "fc": torch.nn.Linear(4, 2), "bn": torch.nn.BatchNorm1d(2, affine=False)})
    with torch.no_grad():
        o, i, h, w = torch.meshgrid(torch.arange(3), torch.arange(2), torch.arange(3), torch.arange(3), indexing="ij")
        model["conv"].weight.copy_((1000 * o + 100 * i + 10 * h + w).float())
        model["conv"].bias.copy_(-torch.arange(3).float())
        model["fc"].weight.copy_(0.5 * torch.arange(8).float().reshape(2, 4))
        model["fc"].bias.copy_(0.25 + torch.arange(2).float())
        model["bn"].running_mean.copy_(torch.arange(2).float() + 1)
        model["bn"].running_var.copy_(2 * (torch.arange(2).float() + 1))
        model["bn"].num_batches_tracked.fill_(7)
    state = dict(model.state_dict())
    state["extra.f64"] = torch.arange(6, dtype=torch.float64).reshape(2, 3) / 8
    write(OUT, state, {"format": "pt", "source": "scripts/make_golden_safetensors.py"})
    back, meta = read(OUT)
    assert all(torch.equal(back[k], state[k]) for k in state), "round trip through the hand-written format failed"
    print("wrote", OUT, os.path.getsize(OUT), "bytes:", ", ".join(f"{k} {tuple(v.shape)}" for k, v in sorted(state.items())))


if __name__ == "__main__":
    main()
