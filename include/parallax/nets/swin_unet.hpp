// parallax/nets/swin_unet.hpp: the thesis's Swin (U-Net) view-synthesis net (SPEC §1.2, SwinTransformer_cfg1).
//
// Shape<H, W, 3> in [0, 1] -> the other view of the stereo pair, Shape<H, W, 3>. Encoder: patch
// embedding, 4 Swin stages with 2x2 merges, LayerNorm; the direction token at the bottleneck;
// decoder: patch expanding with [decoder, skip] concatenations of the encoder stages' inputs, a
// final x-patch expansion, a 1x1 conv, and a mix with the raw image before the sigmoid.
// forward(image, direction, y, cache, ctx) = decode(encode(image), direction); direction 0 predicts
// the right view from the left, 1 the left from the right. Depths [2,2,2,2] (Decision 1).
//   SwinUNetCpu<Shape<64, 64, 3>> net;           // embed 32, window 8, patch 2
//   net.forward(left, 0.f, right_pred, cache, ctx);
#pragma once

#include "parallax/nets/detail/swin_net.hpp"

namespace parallax {

template <ShapeType InShape, std::size_t Embed = 96, std::size_t Window = detail::default_swin_window(InShape::dim(0), InShape::dim(1), 2),
          std::size_t Patch = 2, class DepthsT = Depths<2, 2, 2, 2>, class HeadsT = Heads<3, 6, 12, 24>, class T = float>
using SwinUNet = detail::SwinNet<InShape, Embed, Window, Patch, DepthsT, HeadsT, true, T>;

// The paper preset: embed 96, heads 3/6/12/24 (head dim 32), the thesis's window for the resolution.
template <ShapeType InShape, class T = float>
using SwinUNetPaper = SwinUNet<InShape, 96, detail::default_swin_window(InShape::dim(0), InShape::dim(1), 2), 2,
                               Depths<2, 2, 2, 2>, Heads<3, 6, 12, 24>, T>;
// The CPU preset (Decision 2): embed 32, heads 1/2/4/8 (head dim 32 still).
template <ShapeType InShape, class T = float>
using SwinUNetCpu = SwinUNet<InShape, 32, detail::default_swin_window(InShape::dim(0), InShape::dim(1), 2), 2,
                             Depths<2, 2, 2, 2>, Heads<1, 2, 4, 8>, T>;

}  // namespace parallax
