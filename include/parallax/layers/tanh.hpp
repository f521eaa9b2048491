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
#include "parallax/layers/concepts.hpp"

#include <cstdint>

namespace parallax {

template <ShapeType InShape, class T = float>
struct TanhLayer {
    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::uint32_t version = 1;
    struct Cache {};

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache&, Context& ctx) const
    {
        y.resize(x.batch());
        kernels::for_blocks(ctx.pool, x.size(), kernels::parallel_grain, [&](std::size_t b, std::size_t e) {
            kernels::tanh_forward(x.data() + b, y.data() + b, e - b);
        });
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache&, Context& ctx)
    {
        dx.resize(x.batch());
        kernels::for_blocks(ctx.pool, x.size(), kernels::parallel_grain, [&](std::size_t b, std::size_t e) {
            kernels::tanh_backward(y.data() + b, dy.data() + b, dx.data() + b, e - b);
        });
    }

    template <class F>
    void visit_parameters(F&&)
    {
    }
};

struct Tanh {
    template <ShapeType InShape, class T = float>
    using bind = TanhLayer<InShape, T>;
};

}  // namespace parallax
