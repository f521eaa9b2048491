// parallax/layers/linear.hpp: y = x W^T + b over the last dimension (torch.nn.Linear).
//
// Input Shape<..., In>, output Shape<..., Out>: every leading index (a token, a pixel) is a row, so
// the same layer serves an MLP on Shape<In> and a Swin projection on Shape<L, C>. W is (Out, In) as
// in PyTorch, so weights load from a state_dict without transposition.
//   using Proj = parallax::Linear<384>;                       // config
//   Proj::bind<parallax::Shape<64, 96>> proj;                 // (64 tokens, 96) -> (64, 384)
#pragma once

#include "parallax/core/gemm.hpp"
#include "parallax/core/kernels.hpp"
#include "parallax/layers/concepts.hpp"

#include <cmath>
#include <cstdint>

namespace parallax {

namespace detail {
// The passes of every Linear, out of line with their sizes at run time: each layer shape is then one
// call, not its own copy of the bias loops (the GEMM is shared already).
// y (rows, out) = x (rows, in) W^T + b; b may be null.
template <class T>
PARALLAX_NOINLINE void linear_forward(const T* x, const T* w, const T* b, T* y, std::size_t rows, std::size_t in, std::size_t out,
                                      ThreadPool* pool)
{
    if (b)
        for (std::size_t r = 0; r < rows; ++r) std::copy_n(b, out, y + r * out);
    gemm(Trans::no, Trans::yes, rows, out, in, T(1), x, in, w, in, b ? T(1) : T(0), y, out, pool);
}
// dx = dy W.
template <class T>
PARALLAX_NOINLINE void linear_backward_input(const T* w, const T* dy, T* dx, std::size_t rows, std::size_t in, std::size_t out,
                                             ThreadPool* pool)
{
    gemm(Trans::no, Trans::no, rows, in, out, T(1), dy, out, w, in, T(0), dx, in, pool);
}
// dW += dy^T x; db += the column sums of dy (db may be null).
template <class T>
PARALLAX_NOINLINE void linear_backward_params(const T* x, const T* dy, T* dw, T* db, std::size_t rows, std::size_t in, std::size_t out,
                                              ThreadPool* pool)
{
    gemm(Trans::yes, Trans::no, out, in, rows, T(1), dy, out, x, in, T(1), dw, in, pool);
    if (db)
        for (std::size_t r = 0; r < rows; ++r) kernels::add(db, dy + r * out, db, out);
}
}  // namespace detail

template <ShapeType InShape, std::size_t OutFeatures, bool HasBias = true, class T = float>
struct LinearLayer {
    static_assert(OutFeatures > 0, "parallax::Linear: the number of output features must be > 0");
    using in_shape = InShape;
    using out_shape = with_last<InShape, OutFeatures>;
    using value_type = T;
    static constexpr std::size_t in_features = InShape::last();
    static constexpr std::size_t out_features = OutFeatures;
    static constexpr bool has_bias = HasBias;
    static constexpr std::size_t rows_per_sample = InShape::size / in_features;
    static constexpr std::uint32_t version = 1;

    Param<Shape<OutFeatures, in_features>, T> weight;  // (Out, In)
    Param<Shape<OutFeatures>, T> bias;                 // (Out); unused and not visited without bias
    struct Cache {};

    // PyTorch's reset_parameters: kaiming_uniform(a = sqrt(5)) = U(+-1/sqrt(In)) for W and b.
    void init(Rng& rng)
    {
        const T bound = T(1) / std::sqrt(T(in_features));
        fill_uniform(weight.value, rng, -bound, bound);
        if constexpr (HasBias) fill_uniform(bias.value, rng, -bound, bound);
    }

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache&, Context& ctx) const
    {
        y.resize(x.batch());
        detail::linear_forward(x.data(), weight.data(), HasBias ? bias.data() : nullptr, y.data(), x.batch() * rows_per_sample,
                               in_features, OutFeatures, ctx.pool);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache&, Context& ctx)
    {
        backward_input(dy, dx, ctx);
        backward_params(x, dy, ctx);
    }

    // backward's two halves, for a block that needs dx before it has x (the Swin MLP recomputes
    // GELU's output, fc2's input, in the same pass as GELU's gradient, which needs fc2's dx).
    void backward_input(const Tensor<out_shape, T>& dy, Tensor<in_shape, T>& dx, Context& ctx) const
    {
        dx.resize(dy.batch());
        detail::linear_backward_input(weight.data(), dy.data(), dx.data(), dy.batch() * rows_per_sample, in_features, OutFeatures, ctx.pool);
    }
    void backward_params(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& dy, Context& ctx)
    {
        detail::linear_backward_params(x.data(), dy.data(), weight.grad.data(), HasBias ? bias.grad.data() : nullptr,
                                       x.batch() * rows_per_sample, in_features, OutFeatures, ctx.pool);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        f(std::string_view("weight"), weight);
        if constexpr (HasBias) f(std::string_view("bias"), bias);
    }
};

template <std::size_t OutFeatures, bool HasBias = true>
struct Linear {
    template <ShapeType InShape, class T = float>
    using bind = LinearLayer<InShape, OutFeatures, HasBias, T>;
};

}  // namespace parallax
