// parallax/nets/cnn_unet.hpp: the thesis's CNN (U-Net) view-synthesis net, `U_Net` (SPEC §1.4, §1.5).
//
// Shape<H, W, 3> image in [0, 1] -> Shape<H, W, 3> predicted other view (sigmoid), H and W multiples
// of 16. Encoder Conv1..Conv5 (ConvBlocks of Base * {1, 2, 4, 8, 16}, max-pool between), direction
// token after Conv5, decoder Up5..Up2 (UpConv) each followed by cat((e_k, up)) and Up_conv (ConvBlock),
// head Conv 1x1 + sigmoid. Names are the thesis code's state_dict names (Conv1.conv.0.weight, Up5.up.1.weight,
// image_identity_merge.merge.weight, Conv.bias, ...), so its checkpoints load with io::load_safetensors.
// encode() returns the bottleneck and the skips e4..e1, which are all features (SPEC §1.6).
//   parallax::CnnUNetPaper<parallax::Shape<64, 64, 3>> net;   // 56 base channels, 27,242,827 parameters
//   net.forward(left, 0.f, right_pred, cache, ctx);           // direction 0: left -> right
#pragma once

#include "parallax/nets/detail/cnn_net.hpp"

namespace parallax {

template <ShapeType InShape, std::size_t Base, class T = float>
using CnnUNet = detail::CnnNet<InShape, Base, true, T>;

// Decision 2: the thesis's 56 base channels, and a CPU-sized preset for the RL experiments.
template <ShapeType InShape>
using CnnUNetPaper = CnnUNet<InShape, 56>;
template <ShapeType InShape>
using CnnUNetCpu = CnnUNet<InShape, 16>;

}  // namespace parallax
