// parallax/layers/detail/elementwise.hpp: the one layer behind every elementwise activation.
//
// GELU, ReLU, Tanh and Sigmoid differ only in their kernel pair (core/kernels.hpp) and in whether the
// backward kernel reads the input or the output, so each activation header is its comment and an alias
// of this template; a fix here reaches all four. Shape-preserving, no parameters, an empty cache; large
// batches are cut into blocks across ctx.pool (kernels::for_blocks), so any thread count gives the same bits.
//   template <ShapeType S, class T = float>
//   using TanhLayer = detail::ElementwiseLayer<S, T, kernels::tanh_forward<T>, kernels::tanh_backward<T>, detail::GradFrom::output>;
//   struct Tanh : detail::ElementwiseConfig<TanhLayer> {};
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/layers/concepts.hpp"

#include <cstddef>
#include <cstdint>

namespace parallax::detail {

// What the backward kernel's first argument is: the layer's input x (GELU, ReLU) or its output y
// (Tanh, Sigmoid: their derivatives are cheapest from y).
enum class GradFrom { input, output };

template <ShapeType InShape, class T, void (*Forward)(const T*, T*, std::size_t),
          void (*Backward)(const T*, const T*, T*, std::size_t), GradFrom From>
struct ElementwiseLayer {
    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::uint32_t version = 1;
    struct Cache {};

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache&, Context& ctx) const
    {
        y.resize(x.batch());
        kernels::for_blocks(ctx.pool, x.size(), kernels::parallel_grain,
                            [&](std::size_t b, std::size_t e) { Forward(x.data() + b, y.data() + b, e - b); });
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache&, Context& ctx)
    {
        dx.resize(x.batch());
        const T* from = From == GradFrom::input ? x.data() : y.data();
        kernels::for_blocks(ctx.pool, x.size(), kernels::parallel_grain,
                            [&](std::size_t b, std::size_t e) { Backward(from + b, dy.data() + b, dx.data() + b, e - b); });
    }

    template <class F>
    void visit_parameters(F&&)
    {
    }
};

// The config users write (GELU, ReLU, ...): binds to its layer alias. Each activation derives its own
// named struct from it, so diagnostics and nets still read `parallax::GELU`.
template <template <ShapeType, class> class Layer>
struct ElementwiseConfig {
    template <ShapeType InShape, class T = float>
    using bind = Layer<InShape, T>;
};

}  // namespace parallax::detail
