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
#include "parallax/layers/concepts.hpp"

#include <cstdint>

namespace parallax {

template <ShapeType InShape, class T = float>
struct ReLULayer {
    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::uint32_t version = 1;
    struct Cache {};

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache&, Context& ctx) const
    {
        y.resize(x.batch());
        kernels::for_blocks(ctx.pool, x.size(), kernels::parallel_grain, [&](std::size_t b, std::size_t e) {
            kernels::relu_forward(x.data() + b, y.data() + b, e - b);
        });
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache&, Context& ctx)
    {
        dx.resize(x.batch());
        kernels::for_blocks(ctx.pool, x.size(), kernels::parallel_grain, [&](std::size_t b, std::size_t e) {
            kernels::relu_backward(x.data() + b, dy.data() + b, dx.data() + b, e - b);
        });
    }

    template <class F>
    void visit_parameters(F&&)
    {
    }
};

struct ReLU {
    template <ShapeType InShape, class T = float>
    using bind = ReLULayer<InShape, T>;
};

}  // namespace parallax
