// parallax/layers/tanh.hpp: Tanh, y = tanh(x) elementwise (torch.nn.Tanh).
//
// Shape-preserving: input and output are Shape<...> of any rank. No parameters, an empty cache.
// Reference: the PPO policy and value MLPs' activation (SPEC Decision 18); backward uses y: 1 - y^2.
// Large batches are cut into blocks across ctx.pool (kernels::for_blocks), elementwise, so any
// thread count gives the same bits.
//   using Net = parallax::Sequential<parallax::Shape<64>, parallax::Linear<64>, parallax::Tanh>;
//   parallax::Tanh::bind<parallax::Shape<8, 8, 16>> act;   // (8, 8, 16) -> (8, 8, 16)
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/layers/detail/elementwise.hpp"

namespace parallax {

template <ShapeType InShape, class T = float>
using TanhLayer = detail::ElementwiseLayer<InShape, T, kernels::tanh_forward<T>, kernels::tanh_backward<T>, detail::GradFrom::output>;

struct Tanh : detail::ElementwiseConfig<TanhLayer> {};

}  // namespace parallax
