// parallax/nets/cnn_encoder_decoder.hpp: the thesis's CNN (Encoder-Decoder) view-synthesis net, `U_Net_NoSkip` (SPEC §1.4, §1.5).
//
// Shape<H, W, 3> image in [0, 1] -> Shape<H, W, 3> predicted other view (sigmoid), H and W multiples
// of 16. The CNN U-Net without skips: Conv1..Conv5 with max-pools, direction token after Conv5, then
// Up5..Up2 (UpConv) each followed by Small_conv (a ConvBlock that keeps the channel count), head
// Conv 1x1 + sigmoid. Names are the thesis code's (Small_conv5.conv.0.weight, ...), for io::load_safetensors.
// encode() returns the bottleneck alone.
//   parallax::CnnEncoderDecoderPaper<parallax::Shape<64, 64, 3>> net;   // 24,843,787 parameters
//   net.encode(left, latent, cache, ctx);                               // latent.bottleneck: (4, 4, 896)
#pragma once

#include "parallax/nets/detail/cnn_net.hpp"

namespace parallax {

template <ShapeType InShape, std::size_t Base, class T = float>
using CnnEncoderDecoder = detail::CnnNet<InShape, Base, false, T>;

// Decision 2: the thesis's 56 base channels, and a CPU-sized preset for the RL experiments.
template <ShapeType InShape>
using CnnEncoderDecoderPaper = CnnEncoderDecoder<InShape, 56>;
template <ShapeType InShape>
using CnnEncoderDecoderCpu = CnnEncoderDecoder<InShape, 16>;

}  // namespace parallax
