// parallax/layers/relu.hpp: ReLU, y = max(x, 0) elementwise (torch.nn.ReLU).
//
// Shape-preserving: input and output are Shape<...> of any rank. No parameters, an empty cache.
// Reference: Nair & Hinton 2010; the gradient at 0 is 0, as PyTorch.
// Large batches are cut into blocks across ctx.pool (kernels::for_blocks), elementwise, so any
// thread count gives the same bits.
//   using Net = parallax::Sequential<parallax::Shape<64>, parallax::Linear<64>, parallax::ReLU>;
//   parallax::ReLU::bind<parallax::Shape<8, 8, 16>> act;   // (8, 8, 16) -> (8, 8, 16)
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/layers/detail/elementwise.hpp"

namespace parallax {

template <ShapeType InShape, class T = float>
using ReLULayer = detail::ElementwiseLayer<InShape, T, kernels::relu_forward<T>, kernels::relu_backward<T>, detail::GradFrom::input>;

struct ReLU : detail::ElementwiseConfig<ReLULayer> {};

}  // namespace parallax
