// parallax/layers/gelu.hpp: GELU, y = x Phi(x) with the exact erf (torch.nn.GELU(), approximate="none").
//
// Shape-preserving: input and output are Shape<...> of any rank. No parameters, an empty cache.
// Reference: Hendrycks & Gimpel 2016, eq. 1; the Swin MLP activation (SPEC §1.1).
// Large batches are cut into blocks across ctx.pool (kernels::for_blocks), elementwise, so any
// thread count gives the same bits.
//   using Net = parallax::Sequential<parallax::Shape<64>, parallax::Linear<64>, parallax::GELU>;
//   parallax::GELU::bind<parallax::Shape<8, 8, 16>> act;   // (8, 8, 16) -> (8, 8, 16)
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/layers/detail/elementwise.hpp"

namespace parallax {

template <ShapeType InShape, class T = float>
using GELULayer = detail::ElementwiseLayer<InShape, T, kernels::gelu_forward<T>, kernels::gelu_backward<T>, detail::GradFrom::input>;

struct GELU : detail::ElementwiseConfig<GELULayer> {};

}  // namespace parallax
