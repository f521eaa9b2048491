#!/usr/bin/python3
"""Converts user-supplied LPIPS weights to the safetensors file parallax::vision::load_lpips_weights reads.

Inputs (nothing is downloaded): torchvision's VGG16 ImageNet weights (e.g. vgg16-397923af.pth, a
state_dict with features.N.weight/bias) and lpips' linear layers (lpips/weights/v0.1/vgg.pth, with
lin0.model.1.weight ... lin4.model.1.weight). Output: the lpips module's state_dict names
(net.slice1.0.weight, ..., lin4.model.1.weight), float32, PyTorch layout (OIHW).
Run: /usr/bin/python3 scripts/convert_lpips_weights.py vgg16-397923af.pth vgg.pth lpips_vgg.safetensors
"""
import sys

import torch

from lpips_reference import VGG_CONVS, slice_of, state_dict_names, write_safetensors


def main(vgg_path, lin_path, out_path):
    vgg = torch.load(vgg_path, map_location="cpu")
    lin = torch.load(lin_path, map_location="cpu")
    tensors = {}
    for idx, _, _ in VGG_CONVS:
        k = slice_of(idx)
        for part in ("weight", "bias"):
            key = f"features.{idx}.{part}"
            if key not in vgg:
                sys.exit(f"{vgg_path}: no '{key}' (is this torchvision's vgg16 state_dict?)")
            tensors[f"net.slice{k}.{idx}.{part}"] = vgg[key].float().numpy()
    for i in range(5):
        key = f"lin{i}.model.1.weight"
        if key not in lin:
            sys.exit(f"{lin_path}: no '{key}' (is this lpips' v0.1 vgg.pth?)")
        tensors[key] = lin[key].float().numpy()
    for name, shape in state_dict_names():
        if tuple(tensors[name].shape) != shape:
            sys.exit(f"{name}: shape {tuple(tensors[name].shape)}, expected {shape}")
    write_safetensors(out_path, tensors, {"format": "pt", "source": "torchvision vgg16 + lpips v0.1 vgg"})
    print("wrote", out_path, len(tensors), "tensors")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
