#!/usr/bin/env python3
"""Seed corpora for the fuzz harnesses (tests/fuzz/corpus/<harness>/), from tests/data and by hand.

Valid inputs of every loader, small (libFuzzer mutates them; a big seed only slows each run):
copies of the golden PNGs, KITTI fixture files and safetensors file, plus hand-written JSON
configs, manifests, split files, and a checkpoint and safetensors files that fit the harnesses'
nets (written here with struct, in the formats io/checkpoint.hpp and io/safetensors.hpp document).
Run from anywhere: `python3 scripts/make_fuzz_seeds.py` (rewrites the corpus folders).
"""
import json
import os
import shutil
import struct

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
DATA = os.path.join(ROOT, "tests", "data")
OUT = os.path.join(ROOT, "tests", "fuzz", "corpus")
KITTI = os.path.join(DATA, "kitti_tiny", "2011_09_26")


def put(harness, name, data):
    d = os.path.join(OUT, harness)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def read(path):
    with open(path, "rb") as f:
        return f.read()


def fnv1a64(b):
    h = 0xCBF29CE484222325
    for x in b:
        h = ((h ^ x) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def safetensors(tensors, meta=None):
    """tensors: [(name, dtype, shape, bytes)] in data order."""
    header, off = {}, 0
    if meta:
        header["__metadata__"] = meta
    for name, dtype, shape, data in tensors:
        header[name] = {"dtype": dtype, "shape": shape, "data_offsets": [off, off + len(data)]}
        off += len(data)
    text = json.dumps(header, separators=(",", ":"))
    text += " " * ((8 - len(text) % 8) % 8)
    return struct.pack("<Q", len(text)) + text.encode() + b"".join(t[3] for t in tensors)


def f32(values):
    return struct.pack("<%df" % len(values), *values)


def f64(values):
    return struct.pack("<%dd" % len(values), *values)


def records(recs):
    """recs: [(name, dtype code, dims, bytes)] as io/serialize.hpp's write_records."""
    out = struct.pack("<Q", len(recs))
    for name, dtype, dims, data in recs:
        out += struct.pack("<I", len(name)) + name.encode() + struct.pack("<BI", dtype, len(dims))
        out += b"".join(struct.pack("<Q", d) for d in dims) + struct.pack("<Q", len(data)) + data
    return out


def checkpoint(meta, model, opt, blobs):
    body = struct.pack("<Q", len(meta)) + meta.encode() + records(model) + records(opt)
    body += struct.pack("<Q", len(blobs))
    for name, data in blobs:
        body += struct.pack("<I", len(name)) + name.encode() + struct.pack("<Q", len(data)) + data
    size = 24 + len(body) + 8
    head = b"PLXCKPT\0" + struct.pack("<IIQ", 1, 0, size)
    return head + body + struct.pack("<Q", fnv1a64(head + body))


def main():
    shutil.rmtree(OUT, ignore_errors=True)
    # png: 8-bit RGB, 16-bit grey, a KITTI frame.
    put("png", "golden_rgb8.png", read(os.path.join(DATA, "golden_rgb8.png")))
    put("png", "golden_depth16.png", read(os.path.join(DATA, "golden_depth16.png")))
    put("png", "kitti_frame.png", read(os.path.join(KITTI, "2011_09_26_drive_0001_sync", "image_02", "data", "0000000000.png")))

    # json_config: the fuzz config's schema (ViewSynthesisTrainOptions inside), and overrides.
    put("json_config", "train.json", json.dumps({"net": "swin_unet", "seed": 7, "baselines": [0.5], "level": -1,
                                                  "train": {"batch": 8, "epochs": 50, "warmup_epochs": 10,
                                                            "adamw": {"lr": 5e-4, "weight_decay": 0.05},
                                                            "loss": {"kind": "smooth_l1", "beta": 1.0}},
                                                  "eval": {"images": 0, "batch": 8, "train_mode": False}}, indent=1))
    put("json_config", "comments.json", '{\n  // a comment\n  "checkpoint_every": 1e3, "out": "runs/a"\n}\n')
    put("json_config", "overrides.txt", "--seed=3\n--train.batch\n16\n--eval.train_mode\n--baselines=[0.5,1.0]\n")

    # safetensors: PyTorch's golden file, and files that fit the harness's conv net and MLP.
    put("safetensors", "golden_torch.safetensors", read(os.path.join(DATA, "golden_torch.safetensors")))
    put("safetensors", "conv.safetensors", safetensors([("0.bias", "F32", [3], f32([0.5, -1, 2])),
                                                        ("0.weight", "F32", [3, 2, 3, 3], f32([i / 8 for i in range(54)]))],
                                                       {"format": "pt"}))
    put("safetensors", "mlp.safetensors", safetensors([("0.bias", "F64", [3], f64([1, 2, 3])),
                                                       ("0.weight", "F64", [3, 4], f64(range(12))),
                                                       ("1.bias", "F32", [2], f32([0, 1])),
                                                       ("1.weight", "F32", [2, 3], f32(range(6)))]))

    # checkpoint: the harness's Linear(4->3), Linear(3->2) net and its Adam-shaped state.
    model = [("0.weight", 0, [3, 4], f32(range(12))), ("0.bias", 0, [3], f32([1, 2, 3])),
             ("1.weight", 0, [2, 3], f32(range(6))), ("1.bias", 0, [2], f32([0, 1]))]
    opt = [("exp_avg", 0, [23], f32([0.5] * 23)), ("exp_avg_sq", 0, [23], f32([0.25] * 23)), ("step", 2, [1], struct.pack("<Q", 12))]
    meta = json.dumps({"program": "fuzz", "config": {"lr": 3e-4, "seeds": [1, 2]}, "log": ["{\"step\":1}"]})
    ckpt = checkpoint(meta, model, opt, [("rng", bytes(range(32)))])
    put("checkpoint", "valid.ckpt", ckpt)
    put("checkpoint", "valid_resealed.ckpt", b"\x01" + ckpt)  # first byte odd: the harness reseals what follows

    # kitti_calibration: cam file, NUL, velo file.
    put("kitti_calibration", "fixture.txt", read(os.path.join(KITTI, "calib_cam_to_cam.txt")) + b"\0" + read(os.path.join(KITTI, "calib_velo_to_cam.txt")))

    # velodyne: the fixture's scans.
    for n in ("0000000000", "0000000005"):
        put("velodyne", n + ".bin", read(os.path.join(KITTI, "2011_09_26_drive_0001_sync", "velodyne_points", "data", n + ".bin")))

    # split_file: Monodepth2's format.
    put("split_file", "eigen_head.txt", "2011_09_26/2011_09_26_drive_0002_sync 0000000069 l\n2011_09_26/2011_09_26_drive_0002_sync 54 r\n\n"
                                        "2011_10_03/2011_10_03_drive_0047_sync 768 l\n")

    # stereo_manifest: the format of docs/CONVENTIONS.md.
    put("stereo_manifest", "manifest.json", json.dumps({
        "format": "parallax-stereo-v1", "width": 6, "height": 4, "fx": 3.0, "fy": 3.0, "cx": 2.5, "cy": 1.5, "seed": 1,
        "splits": {"train": 2, "test": 1},
        "pairs": [{"split": "train", "id": "000000", "baseline": 0.5, "position": [1, 2, 3], "quaternion": [1, 0, 0, 0]},
                  {"split": "train", "id": "000001", "baseline": 0.5, "position": [1, 2, 3], "quaternion": [1, 0, 0, 0]},
                  {"split": "test", "id": "000000", "baseline": 1.0, "position": [4, 5, 6], "quaternion": [0, 1, 0, 0]}]}, indent=1))
    total = sum(len(fs) for _, _, fs in os.walk(OUT))
    print("make_fuzz_seeds: wrote %d seeds under %s" % (total, os.path.relpath(OUT, ROOT)))


if __name__ == "__main__":
    main()
