// parallax/layers/sigmoid.hpp: Sigmoid, y = 1 / (1 + exp(-x)) elementwise (torch.nn.Sigmoid).
//
// Shape-preserving: input and output are Shape<...> of any rank. No parameters, an empty cache.
// Reference: the view-synthesis heads' output activation; backward uses y: y (1 - y).
// Large batches are cut into blocks across ctx.pool (kernels::for_blocks), elementwise, so any
// thread count gives the same bits.
//   using Net = parallax::Sequential<parallax::Shape<64>, parallax::Linear<64>, parallax::Sigmoid>;
//   parallax::Sigmoid::bind<parallax::Shape<8, 8, 16>> act;   // (8, 8, 16) -> (8, 8, 16)
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/layers/detail/elementwise.hpp"

namespace parallax {

template <ShapeType InShape, class T = float>
using SigmoidLayer = detail::ElementwiseLayer<InShape, T, kernels::sigmoid_forward<T>, kernels::sigmoid_backward<T>, detail::GradFrom::output>;

struct Sigmoid : detail::ElementwiseConfig<SigmoidLayer> {};

}  // namespace parallax
