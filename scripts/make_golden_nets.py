#!/usr/bin/python3
"""PyTorch references of the thesis's four view-synthesis nets, and golden files for the C++ parity tests.

The nets are written from SPEC.md §1 (not copied from the thesis repository):
  SwinUNet   = SwinTransformer_cfg1      (§1.1, §1.2)   Swin (U-Net)
  SwinED     = SwinTransformer_wh_skipv2 (§1.3)         Swin (Encoder-Decoder)
  UNet       = U_Net                     (§1.4, §1.5)   CNN (U-Net)
  UNetNoSkip = U_Net_NoSkip              (§1.4, §1.5)   CNN (Encoder-Decoder)
with the thesis code's module names, so state_dict keys are the names a thesis checkpoint has.

Run with the system interpreter (python3-torch 1.13): /usr/bin/python3 scripts/make_golden_nets.py
It prints the paper-preset parameter counts (the SPEC's cross-check: Swin U-Net at 96x384, window
6: 27,640,089; CNN U-Net 27,242,827; CNN ED 24,843,787) and writes, per net, into tests/data:
  nets_<net>_weights.safetensors   the state_dict (F32; 4-D conv kernels OIHW as in PyTorch;
                                   BatchNorm's num_batches_tracked as I64, as torch saves it)
  nets_<net>_io.safetensors        "input" (B, H, W, 3) NHWC, in [0, 1];
                                   "eval.dir0", "eval.dir1": outputs in eval mode (BN running stats);
                                   "train.dir0", "train.dir1": outputs in train mode (BN batch stats,
                                   drop_path_rate 0), each from the weights as stored;
                                   "dy": d loss / d output of loss = L1(train.dir1, target) (mean),
                                   "grad.<name>": d loss / d parameter (PyTorch layout) for every
                                   parameter the forward uses;
                                   "after.<buffer>": BN running statistics after that train forward.
The weights files hold what a thesis checkpoint holds beyond the parameters: BN's num_batches_tracked
and, for Swin, every block's relative_position_index (I64) and attn_mask (shifted blocks), so the
C++ tests load them as thesis checkpoints load: non-strict, with exactly those names left over.
Outputs are NHWC. The reference runs in float64 from float32 weights and stores float32 results.
Reduced sizes keep the files small: CNN Base 2 and Swin embed 4 (heads 1, 2, 4, 8: head dim 4,
patch 2, window 4, so stage 2 is clamped to its 4x4 resolution and stage 3 to 2x2) at 32x32, batch 2.
Weights are PyTorch's default initialisation, then every norm's affine parameters, the BN running
statistics and the relative-position bias tables are randomised so that none of them is trivial.
"""
import json
import os
import struct

import torch
import torch.nn as nn
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "tests", "data")
DTYPES = {torch.float32: "F32", torch.float64: "F64", torch.int64: "I64"}


# ---- Swin building blocks (SPEC §1.1) ---------------------------------------------------------------

def drop_path(x, p, training):
    # timm 0.4.12: per sample, keep = 1 - p, mask = floor(keep + U[0, 1)), x / keep * mask.
    if p == 0.0 or not training:
        return x
    keep = 1 - p
    mask = torch.floor(keep + torch.rand((x.shape[0],) + (1,) * (x.ndim - 1), dtype=x.dtype))
    return x / keep * mask


class Mlp(nn.Module):
    def __init__(self, dim, hidden):
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.fc2 = nn.Linear(hidden, dim)

    def forward(self, x):
        return self.fc2(F.gelu(self.fc1(x)))


def window_partition(x, ws):  # (B, H, W, C) -> (B * nW, ws, ws, C), windows (b, row, col) row-major
    B, H, W, C = x.shape
    x = x.view(B, H // ws, ws, W // ws, ws, C)
    return x.permute(0, 1, 3, 2, 4, 5).contiguous().view(-1, ws, ws, C)


def window_reverse(w, ws, H, W):
    B = int(w.shape[0] / (H * W / ws / ws))
    x = w.view(B, H // ws, W // ws, ws, ws, -1)
    return x.permute(0, 1, 3, 2, 4, 5).contiguous().view(B, H, W, -1)


class WindowAttention(nn.Module):
    def __init__(self, dim, ws, heads):
        super().__init__()
        self.ws, self.heads = ws, heads
        self.scale = (dim // heads) ** -0.5
        self.relative_position_bias_table = nn.Parameter(torch.zeros((2 * ws - 1) ** 2, heads))
        coords = torch.stack(torch.meshgrid(torch.arange(ws), torch.arange(ws), indexing="ij")).flatten(1)
        rel = (coords[:, :, None] - coords[:, None, :]).permute(1, 2, 0)  # query minus key
        index = (rel[:, :, 0] + ws - 1) * (2 * ws - 1) + (rel[:, :, 1] + ws - 1)
        self.register_buffer("relative_position_index", index)  # persistent, as in the thesis checkpoints
        self.qkv = nn.Linear(dim, 3 * dim, bias=True)
        self.proj = nn.Linear(dim, dim)
        nn.init.trunc_normal_(self.relative_position_bias_table, std=0.02)

    def forward(self, x, mask):
        B_, N, C = x.shape
        qkv = self.qkv(x).reshape(B_, N, 3, self.heads, C // self.heads).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0] * self.scale, qkv[1], qkv[2]
        attn = q @ k.transpose(-2, -1)
        bias = self.relative_position_bias_table[self.relative_position_index.view(-1)].view(N, N, -1)
        attn = attn + bias.permute(2, 0, 1).unsqueeze(0)
        if mask is not None:
            nW = mask.shape[0]
            attn = attn.view(B_ // nW, nW, self.heads, N, N) + mask[None, :, None]
            attn = attn.view(-1, self.heads, N, N)
        attn = attn.softmax(-1)
        return self.proj((attn @ v).transpose(1, 2).reshape(B_, N, C))


class SwinBlock(nn.Module):
    def __init__(self, dim, res, heads, ws, shift, dpr):
        super().__init__()
        if min(res) <= ws:  # the clamp rule
            shift, ws = 0, min(res)
        self.res, self.ws, self.shift, self.dpr = res, ws, shift, dpr
        self.norm1 = nn.LayerNorm(dim)
        self.attn = WindowAttention(dim, ws, heads)
        self.norm2 = nn.LayerNorm(dim)
        self.mlp = Mlp(dim, 4 * dim)
        mask = None
        if shift > 0:
            H, W = res
            img = torch.zeros(1, H, W, 1)
            cnt = 0
            for hs in (slice(0, -ws), slice(-ws, -shift), slice(-shift, None)):
                for wsl in (slice(0, -ws), slice(-ws, -shift), slice(-shift, None)):
                    img[:, hs, wsl, :] = cnt
                    cnt += 1
            mw = window_partition(img, ws).view(-1, ws * ws)
            mask = mw.unsqueeze(1) - mw.unsqueeze(2)
            mask = mask.masked_fill(mask != 0, -100.0).masked_fill(mask == 0, 0.0)
        self.register_buffer("attn_mask", mask)  # None (not stored) without a shift

    def forward(self, x):
        H, W = self.res
        B, L, C = x.shape
        shortcut = x
        x = self.norm1(x).view(B, H, W, C)
        if self.shift > 0:
            x = torch.roll(x, (-self.shift, -self.shift), dims=(1, 2))
        w = window_partition(x, self.ws).view(-1, self.ws * self.ws, C)
        mask = None if self.attn_mask is None else self.attn_mask.to(x.dtype)
        w = self.attn(w, mask).view(-1, self.ws, self.ws, C)
        x = window_reverse(w, self.ws, H, W)
        if self.shift > 0:
            x = torch.roll(x, (self.shift, self.shift), dims=(1, 2))
        x = shortcut + drop_path(x.view(B, L, C), self.dpr, self.training)
        return x + drop_path(self.mlp(self.norm2(x)), self.dpr, self.training)


class PatchEmbed(nn.Module):
    def __init__(self, patch, embed):
        super().__init__()
        self.proj = nn.Conv2d(3, embed, patch, patch)
        self.norm = nn.LayerNorm(embed)

    def forward(self, x):
        return self.norm(self.proj(x).flatten(2).transpose(1, 2))


class PatchMerging(nn.Module):
    def __init__(self, res, dim):
        super().__init__()
        self.res = res
        self.reduction = nn.Linear(4 * dim, 2 * dim, bias=False)
        self.norm = nn.LayerNorm(4 * dim)

    def forward(self, x):
        H, W = self.res
        B, L, C = x.shape
        x = x.view(B, H, W, C)
        x = torch.cat([x[:, 0::2, 0::2], x[:, 1::2, 0::2], x[:, 0::2, 1::2], x[:, 1::2, 1::2]], -1)
        return self.reduction(self.norm(x.view(B, -1, 4 * C)))


class PatchExpand(nn.Module):  # also FinalPatchExpand_X4 with scale = patch, out = dim
    def __init__(self, res, dim, scale, out):
        super().__init__()
        self.res, self.scale, self.out = res, scale, out
        self.expand = nn.Linear(dim, scale * scale * out, bias=False)
        self.norm = nn.LayerNorm(out)

    def forward(self, x):
        H, W = self.res
        x = self.expand(x)
        B, L, C = x.shape
        s, c = self.scale, self.out
        # einops 'b h w (p1 p2 c) -> b (h p1) (w p2) c'
        x = x.view(B, H, W, s, s, c).permute(0, 1, 3, 2, 4, 5).reshape(B, H * s * W * s, c)
        return self.norm(x)


class BasicLayer(nn.Module):
    def __init__(self, dim, res, depth, heads, ws, dpr, downsample=None, upsample=None):
        super().__init__()
        self.blocks = nn.ModuleList([SwinBlock(dim, res, heads, ws, 0 if i % 2 == 0 else ws // 2, dpr[i]) for i in range(depth)])
        if downsample:
            self.downsample = PatchMerging(res, dim)
        if upsample:
            self.upsample = PatchExpand(res, dim, 2, dim // 2)

    def forward(self, x):
        for b in self.blocks:
            x = b(x)
        if hasattr(self, "downsample"):
            x = self.downsample(x)
        if hasattr(self, "upsample"):
            x = self.upsample(x)
        return x


class ImageIdentityMerging(nn.Module):  # SPEC §1.5, on (B, L, C) tokens
    def __init__(self, dim):
        super().__init__()
        self.merge = nn.Linear(dim + 1, dim, bias=False)
        self.norm = nn.LayerNorm(dim)

    def forward(self, x, identity):
        ones = torch.ones(x.shape[0], x.shape[1], 1, dtype=x.dtype) * identity
        return self.norm(self.merge(torch.cat([x, ones], dim=2)))


class SwinUNet(nn.Module):
    """SwinTransformer_cfg1: depths [2, 2, 2, 2], the raw-image skip and up_linear head (SPEC §1.2)."""

    skips = True

    def __init__(self, img, patch, ws, embed, heads, depths=(2, 2, 2, 2), drop_path_rate=0.1):
        super().__init__()
        H, W = img
        self.img, self.patch, self.embed = img, patch, embed
        n = len(depths)
        dpr = torch.linspace(0, drop_path_rate, sum(depths)).tolist()
        self.patch_embed = PatchEmbed(patch, embed)
        res = [(H // patch // 2 ** i, W // patch // 2 ** i) for i in range(n)]
        self.layers = nn.ModuleList([
            BasicLayer(embed * 2 ** i, res[i], depths[i], heads[i], ws, dpr[sum(depths[:i]):sum(depths[:i + 1])],
                       downsample=i < n - 1) for i in range(n)])
        self.norm = nn.LayerNorm(embed * 2 ** (n - 1))
        self.image_identity_merge = ImageIdentityMerging(embed * 2 ** (n - 1))
        ups, cats = [], []
        for inx in range(n):
            k = n - 1 - inx
            dim = embed * 2 ** k
            cats.append(nn.Linear(2 * dim, dim) if inx > 0 else nn.Identity())
            if inx == 0:
                ups.append(PatchExpand(res[k], dim, 2, dim // 2))
            else:
                ups.append(BasicLayer(dim, res[k], depths[k], heads[k], ws, dpr[sum(depths[:k]):sum(depths[:k + 1])],
                                      upsample=inx < n - 1))
        self.layers_up = nn.ModuleList(ups)
        self.concat_back_dim = nn.ModuleList(cats)
        self.norm_up = nn.LayerNorm(embed)
        self.up = PatchExpand(res[0], embed, patch, embed)
        self.output = nn.Conv2d(embed, 3, 1, bias=False)
        self.up_linear = nn.Linear(6, 3)
        self.apply(self._init_weights)

    @staticmethod
    def _init_weights(m):
        if isinstance(m, nn.Linear):
            nn.init.trunc_normal_(m.weight, std=0.02)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.LayerNorm):
            nn.init.ones_(m.weight)
            nn.init.zeros_(m.bias)

    def forward(self, x, identity):
        B = x.shape[0]
        H, W = self.img
        x_down = [x]
        x = self.patch_embed(x)
        for layer in self.layers:
            x_down.append(x)
            x = layer(x)
        x = self.image_identity_merge(self.norm(x), identity)
        x = self.layers_up[0](x)
        for inx in range(1, len(self.layers_up)):
            if self.skips:
                x = self.concat_back_dim[inx](torch.cat([x, x_down[4 - inx]], -1))
            x = self.layers_up[inx](x)
        x = self.up(self.norm_up(x)).view(B, H, W, self.embed).permute(0, 3, 1, 2)
        x = self.output(x)
        if self.skips:
            x = self.up_linear(torch.cat([x.permute(0, 2, 3, 1), x_down[0].permute(0, 2, 3, 1)], -1)).permute(0, 3, 1, 2)
        return torch.sigmoid(x)


class SwinED(SwinUNet):
    """SwinTransformer_wh_skipv2: no skips, no raw-image mix; concat_back_dim and up_linear exist but are unused (§1.3)."""

    skips = False


# ---- CNN nets (SPEC §1.4) -----------------------------------------------------------------------------

class conv_block(nn.Module):
    def __init__(self, i, o):
        super().__init__()
        self.conv = nn.Sequential(nn.Conv2d(i, o, 3, 1, 1, bias=True), nn.BatchNorm2d(o), nn.ReLU(inplace=True),
                                  nn.Conv2d(o, o, 3, 1, 1, bias=True), nn.BatchNorm2d(o), nn.ReLU(inplace=True))

    def forward(self, x):
        return self.conv(x)


class up_conv(nn.Module):
    def __init__(self, i, o):
        super().__init__()
        self.up = nn.Sequential(nn.Upsample(scale_factor=2), nn.Conv2d(i, o, 3, 1, 1, bias=True), nn.BatchNorm2d(o),
                                nn.ReLU(inplace=True))

    def forward(self, x):
        return self.up(x)


class UNet(nn.Module):
    """U_Net: filters n1 * {1, 2, 4, 8, 16}, token after Conv5, decoder cat((e_k, d_k)), 1x1 head + sigmoid."""

    skips = True

    def __init__(self, n1=56):
        super().__init__()
        f = [n1, 2 * n1, 4 * n1, 8 * n1, 16 * n1]
        self.Maxpool1, self.Maxpool2, self.Maxpool3, self.Maxpool4 = (nn.MaxPool2d(2, 2) for _ in range(4))
        self.Conv1 = conv_block(3, f[0])
        self.Conv2 = conv_block(f[0], f[1])
        self.Conv3 = conv_block(f[1], f[2])
        self.Conv4 = conv_block(f[2], f[3])
        self.Conv5 = conv_block(f[3], f[4])
        self.image_identity_merge = ImageIdentityMerging(f[4])
        for k in (5, 4, 3, 2):  # Up5: f4 -> f3, ..., Up2: f1 -> f0
            setattr(self, f"Up{k}", up_conv(f[k - 1], f[k - 2]))
            if self.skips:
                setattr(self, f"Up_conv{k}", conv_block(f[k - 1], f[k - 2]))
            else:
                setattr(self, f"Small_conv{k}", conv_block(f[k - 2], f[k - 2]))
        self.Conv = nn.Conv2d(f[0], 3, 1, 1, 0)
        # the token's Linear keeps nn.Linear's default init (the CNN has no _init_weights)

    def forward(self, x, identity):
        e1 = self.Conv1(x)
        e2 = self.Conv2(self.Maxpool1(e1))
        e3 = self.Conv3(self.Maxpool2(e2))
        e4 = self.Conv4(self.Maxpool3(e3))
        e5 = self.Conv5(self.Maxpool4(e4))
        d = self.image_identity_merge(e5.permute(0, 2, 3, 1).flatten(1, 2), identity)  # NHWC tokens
        d = d.view(e5.shape[0], e5.shape[2], e5.shape[3], -1).permute(0, 3, 1, 2)
        for k, skip in ((5, e4), (4, e3), (3, e2), (2, e1)):
            d = getattr(self, f"Up{k}")(d)
            if self.skips:
                d = getattr(self, f"Up_conv{k}")(torch.cat((skip, d), dim=1))
            else:
                d = getattr(self, f"Small_conv{k}")(d)
        return torch.sigmoid(self.Conv(d))


class UNetNoSkip(UNet):
    """U_Net_NoSkip: Small_conv blocks keep the channel count after each up_conv."""

    skips = False


# ---- golden files -------------------------------------------------------------------------------------

def write_safetensors(path, tensors, metadata):
    header, blobs, offset = {"__metadata__": metadata}, [], 0
    for name in sorted(tensors):
        t = tensors[name].detach().contiguous()
        raw = t.numpy().astype(t.numpy().dtype.newbyteorder("<")).tobytes()
        header[name] = {"dtype": DTYPES[t.dtype], "shape": list(t.shape), "data_offsets": [offset, offset + len(raw)]}
        blobs.append(raw)
        offset += len(raw)
    text = json.dumps(header, separators=(",", ":")).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for b in blobs:
            f.write(b)
    os.replace(tmp, path)


def randomise(model, gen):
    """Makes every norm, BN statistic and bias table non-trivial; convs and Linears keep their init."""
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, (nn.LayerNorm, nn.BatchNorm2d)):
                m.weight.copy_(1 + 0.2 * torch.randn(m.weight.shape, generator=gen))
                m.bias.copy_(0.2 * torch.randn(m.bias.shape, generator=gen))
            if isinstance(m, nn.BatchNorm2d):
                m.running_mean.copy_(0.2 * torch.randn(m.running_mean.shape, generator=gen))
                m.running_var.copy_(0.5 + torch.rand(m.running_var.shape, generator=gen))
                m.num_batches_tracked.fill_(3)
            if isinstance(m, WindowAttention):
                m.relative_position_bias_table.copy_(0.5 * torch.randn(m.relative_position_bias_table.shape, generator=gen))
            if isinstance(m, nn.Linear) and isinstance(model, SwinUNet):
                # timm's trunc_normal(0.02) leaves the Swin nets almost linear: use nn.Linear's own scale instead.
                bound = m.in_features ** -0.5
                m.weight.copy_((torch.rand(m.weight.shape, generator=gen) * 2 - 1) * bound)
                if m.bias is not None:
                    m.bias.copy_((torch.rand(m.bias.shape, generator=gen) * 2 - 1) * bound)


def nhwc(t):
    return t.permute(0, 2, 3, 1).contiguous().float()


def golden(name, make, img, batch, seed):
    torch.manual_seed(seed)  # PyTorch's default init draws from the global generator
    model = make()
    gen = torch.Generator().manual_seed(seed)
    randomise(model, gen)
    model = model.float()
    weights = {k: v.clone() for k, v in model.state_dict().items()}
    model = model.double()
    H, W = img
    x = torch.rand(batch, 3, H, W, generator=gen).double()
    target = torch.rand(batch, 3, H, W, generator=gen).double()
    io = {"input": nhwc(x)}
    model.eval()
    with torch.no_grad():
        for d in (0, 1):
            io[f"eval.dir{d}"] = nhwc(model(x, d))
    model.train()
    for d in (0, 1):
        model.load_state_dict(weights)  # a train forward moves BN's running statistics
        with torch.no_grad():
            io[f"train.dir{d}"] = nhwc(model(x, d))
    model.load_state_dict(weights)
    model.zero_grad()
    y = model(x, 1)
    y.retain_grad()
    F.l1_loss(y, target).backward()
    io["dy"] = nhwc(y.grad)
    for k, p in model.named_parameters():
        if p.grad is not None:
            io["grad." + k] = p.grad.float()
    for k, b in model.state_dict().items():
        if "running" in k:
            io["after." + k] = b.float()
    meta = {"generator": "scripts/make_golden_nets.py", "net": name, "layout": "NHWC images; OIHW conv kernels"}
    write_safetensors(os.path.join(DATA, f"nets_{name}_weights.safetensors"), weights, meta)
    write_safetensors(os.path.join(DATA, f"nets_{name}_io.safetensors"), io, meta)
    unused = [k for k, p in model.named_parameters() if p.grad is None]
    n = sum(p.numel() for p in model.parameters())
    print(f"{name}: {n} parameters at the golden size, {len(weights)} state tensors, unused {unused}, "
          f"eval.dir1[0,0,0] {io['eval.dir1'][0, 0, 0].tolist()}")


def count(m):
    return sum(p.numel() for p in m.parameters())


def main():
    torch.set_grad_enabled(True)
    heads = (3, 6, 12, 24)
    print("paper presets (SPEC §1.0 / §1.4 cross-check):")
    print("  Swin U-Net 96x384 p2 ws6 embed 96:", count(SwinUNet((96, 384), 2, 6, 96, heads)), "(SPEC: 27,640,089)")
    print("  Swin ED    96x384 p2 ws6 embed 96:", count(SwinED((96, 384), 2, 6, 96, heads)),
          "(incl. the unused concat_back_dim and up_linear)")
    print("  Swin U-Net 64x64 p2 ws8 embed 96:", count(SwinUNet((64, 64), 2, 8, 96, heads)))
    print("  CNN U-Net n1 56:", count(UNet(56)), "(SPEC: 27,242,827)")
    print("  CNN ED    n1 56:", count(UNetNoSkip(56)), "(SPEC: 24,843,787)")
    os.makedirs(DATA, exist_ok=True)
    img, batch = (32, 32), 2
    golden("cnn_unet", lambda: UNet(2), img, batch, 11)
    golden("cnn_ed", lambda: UNetNoSkip(2), img, batch, 12)
    swin_heads = (1, 2, 4, 8)
    golden("swin_unet", lambda: SwinUNet(img, 2, 4, 4, swin_heads, drop_path_rate=0.0), img, batch, 13)
    golden("swin_ed", lambda: SwinED(img, 2, 4, 4, swin_heads, drop_path_rate=0.0), img, batch, 14)
    total = sum(os.path.getsize(os.path.join(DATA, f)) for f in os.listdir(DATA) if f.startswith("nets_"))
    print("golden files:", total, "bytes in", os.path.normpath(DATA))


if __name__ == "__main__":
    main()
