// parallax/nets/swin_encoder_decoder.hpp: the thesis's Swin (Encoder-Decoder) net (SPEC §1.3, SwinTransformer_wh_skipv2).
//
// The Swin U-Net without skips: same encoder, token and decoder stages, no concatenations, and a
// head of final expansion, 1x1 conv and sigmoid (no raw-image mix). The thesis code constructs
// `concat_back_dim` and `up_linear` but never calls them; parallax does not visit them, so a
// state_dict from that code imports with those names reported as unexpected.
//   SwinEncoderDecoderCpu<Shape<64, 64, 3>> net;
#pragma once

#include "parallax/nets/detail/swin_net.hpp"

namespace parallax {

template <ShapeType InShape, std::size_t Embed = 96, std::size_t Window = detail::default_swin_window(InShape::dim(0), InShape::dim(1), 2),
          std::size_t Patch = 2, class DepthsT = Depths<2, 2, 2, 2>, class HeadsT = Heads<3, 6, 12, 24>, class T = float>
using SwinEncoderDecoder = detail::SwinNet<InShape, Embed, Window, Patch, DepthsT, HeadsT, false, T>;

template <ShapeType InShape, class T = float>
using SwinEncoderDecoderPaper = SwinEncoderDecoder<InShape, 96, detail::default_swin_window(InShape::dim(0), InShape::dim(1), 2), 2,
                                                   Depths<2, 2, 2, 2>, Heads<3, 6, 12, 24>, T>;
template <ShapeType InShape, class T = float>
using SwinEncoderDecoderCpu = SwinEncoderDecoder<InShape, 32, detail::default_swin_window(InShape::dim(0), InShape::dim(1), 2), 2,
                                                 Depths<2, 2, 2, 2>, Heads<1, 2, 4, 8>, T>;

}  // namespace parallax
