// parallax/layers/linear.hpp: y = x W^T + b over the last dimension (torch.nn.Linear).
//
// Input Shape<..., In>, output Shape<..., Out>: every leading index (a token, a pixel) is a row, so
// the same layer serves an MLP on Shape<In> and a Swin projection on Shape<L, C>. W is (Out, In) as
// in PyTorch, so weights load from a state_dict without transposition.
//   using Proj = parallax::Linear<384>;                       // config
//   Proj::bind<parallax::Shape<64, 96>> proj;                 // (64 tokens, 96) -> (64, 384)
#pragma once

#include "parallax/core/gemm.hpp"
#include "parallax/layers/concepts.hpp"

#include <cmath>
#include <cstdint>

namespace parallax {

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
        const std::size_t rows = x.batch() * rows_per_sample;
        if constexpr (HasBias) {
            for (std::size_t r = 0; r < rows; ++r) std::copy_n(bias.data(), OutFeatures, y.data() + r * OutFeatures);
        }
        gemm(Trans::no, Trans::yes, rows, OutFeatures, in_features, T(1), x.data(), in_features, weight.data(),
             in_features, HasBias ? T(1) : T(0), y.data(), OutFeatures, ctx.pool);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache&, Context& ctx)
    {
        const std::size_t rows = x.batch() * rows_per_sample;
        dx.resize(x.batch());
        gemm(Trans::no, Trans::no, rows, in_features, OutFeatures, T(1), dy.data(), OutFeatures, weight.data(),
             in_features, T(0), dx.data(), in_features, ctx.pool);
        gemm(Trans::yes, Trans::no, OutFeatures, in_features, rows, T(1), dy.data(), OutFeatures, x.data(),
             in_features, T(1), weight.grad.data(), in_features, ctx.pool);
        if constexpr (HasBias) {
            T* db = bias.grad.data();
            for (std::size_t r = 0; r < rows; ++r) {
                const T* g = dy.data() + r * OutFeatures;
                for (std::size_t o = 0; o < OutFeatures; ++o) db[o] += g[o];
            }
        }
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
