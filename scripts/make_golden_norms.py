#!/usr/bin/env python3
"""Golden tensors for parallax's BatchNorm2d, LayerNorm and GELU, computed by PyTorch (float32, CPU).

Writes tests/data/golden_batch_norm2d.txt, golden_layer_norm.txt and golden_gelu.txt, read by
tests/layers/golden.hpp. Format: a line "name rank d0 d1 ...", then one line of values ("%.9g",
lossless for float32). Images are stored NHWC (parallax's layout); PyTorch runs them NCHW.
Every gradient is d(sum(y * dy))/d(.), so dy is the upstream gradient.

Run from the repository root with the Debian interpreter that has torch:
    /usr/bin/python3 scripts/make_golden_norms.py
"""
import os

import torch

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data")


def write(path, header, records):
    with open(path, "w") as f:
        f.write("# written by scripts/make_golden_norms.py (torch %s); %s\n" % (torch.__version__, header))
        for name, t in records:
            t = t.detach().to(torch.float32).contiguous()  # callers clone what later steps modify in place
            f.write("%s %d %s\n" % (name, t.dim(), " ".join(str(d) for d in t.shape)))
            f.write(" ".join("%.9g" % v for v in t.reshape(-1).tolist()) + "\n")


def nhwc(t):
    return t.permute(0, 2, 3, 1)


def batch_norm2d():
    n, c, h, w = 2, 4, 3, 5
    bn = torch.nn.BatchNorm2d(c)  # eps 1e-5, momentum 0.1
    with torch.no_grad():
        bn.weight.copy_(torch.rand(c) + 0.5)
        bn.bias.copy_(torch.randn(c))
        bn.running_mean.copy_(torch.randn(c))
        bn.running_var.copy_(torch.rand(c) + 0.5)
    records = [("weight", bn.weight), ("bias", bn.bias),
               ("running_mean0", bn.running_mean.clone()), ("running_var0", bn.running_var.clone())]

    # One training step: batch statistics, then the running update (unbiased variance).
    bn.train()
    x = (torch.randn(n, c, h, w) * 2 + 1).requires_grad_()
    dy = torch.randn(n, c, h, w)
    y = bn(x)
    (y * dy).sum().backward()
    records += [("train_x", nhwc(x)), ("train_y", nhwc(y)), ("train_dy", nhwc(dy)), ("train_dx", nhwc(x.grad)),
                ("train_dweight", bn.weight.grad.clone()), ("train_dbias", bn.bias.grad.clone()),
                ("running_mean1", bn.running_mean.clone()), ("running_var1", bn.running_var.clone())]

    # Then inference with the updated running statistics.
    bn.eval()
    bn.zero_grad()
    x2 = (torch.randn(n, c, h, w) * 2 + 1).requires_grad_()
    dy2 = torch.randn(n, c, h, w)
    y2 = bn(x2)
    (y2 * dy2).sum().backward()
    records += [("eval_x", nhwc(x2)), ("eval_y", nhwc(y2)), ("eval_dy", nhwc(dy2)), ("eval_dx", nhwc(x2.grad)),
                ("eval_dweight", bn.weight.grad), ("eval_dbias", bn.bias.grad)]
    write(os.path.join(OUT, "golden_batch_norm2d.txt"),
          "BatchNorm2d(%d): a train step on an (N=%d, H=%d, W=%d, C=%d) batch, then eval; NHWC" % (c, n, h, w, c),
          records)


def layer_norm():
    b, l, c = 2, 6, 10
    ln = torch.nn.LayerNorm(c)  # eps 1e-5
    with torch.no_grad():
        ln.weight.copy_(torch.rand(c) + 0.5)
        ln.bias.copy_(torch.randn(c))
    x = (torch.randn(b, l, c) * 3 - 1).requires_grad_()
    dy = torch.randn(b, l, c)
    y = ln(x)
    (y * dy).sum().backward()
    write(os.path.join(OUT, "golden_layer_norm.txt"), "LayerNorm(%d) on (B=%d, L=%d, C=%d)" % (c, b, l, c),
          [("weight", ln.weight), ("bias", ln.bias), ("x", x), ("y", y), ("dy", dy), ("dx", x.grad),
           ("dweight", ln.weight.grad), ("dbias", ln.bias.grad)])


def gelu():
    x = (torch.randn(37, 5) * 3).requires_grad_()
    dy = torch.randn(37, 5)
    y = torch.nn.GELU()(x)  # approximate='none': exact erf
    (y * dy).sum().backward()
    write(os.path.join(OUT, "golden_gelu.txt"), "GELU() on (37, 5)",
          [("x", x), ("y", y), ("dy", dy), ("dx", x.grad)])


if __name__ == "__main__":
    torch.manual_seed(0)
    torch.set_num_threads(1)
    batch_norm2d()
    layer_norm()
    gelu()
