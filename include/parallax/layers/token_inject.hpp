// parallax/layers/token_inject.hpp: the direction token at the bottleneck (SPEC §1.5, Decision 7).
//
// Shape<..., C> -> Shape<..., C>: y = LayerNorm(Linear(C + 1 -> C, no bias)([x, direction])) where
// `direction` is one constant channel on every token: 0 = left -> right, 1 = right -> left. Names as
// the thesis code's ImageIdentityMerging: "merge.weight" (C, C + 1), "norm.weight", "norm.bias".
// Unlike a plain Layer, forward and backward take the direction.
//   TokenInjectLayer<Shape<4, 4, 768>> token;
//   token.forward(bottleneck, 1.f, y, cache, ctx);   // predict the left view from the right
#pragma once

#include "parallax/core/workspace.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/layer_norm.hpp"
#include "parallax/layers/linear.hpp"

namespace parallax {

template <ShapeType InShape, class T = float>
struct TokenInjectLayer {
    static constexpr std::size_t channels = InShape::last();
    static constexpr std::size_t rows = InShape::size / channels;
    using in_shape = InShape;
    using out_shape = InShape;
    using with_token = with_last<InShape, channels + 1>;
    using value_type = T;
    static constexpr std::uint32_t version = 1;

    LinearLayer<with_token, channels, false, T> merge;  // (C, C + 1)
    LayerNormLayer<InShape, T> norm;                     // (C)

    struct Cache {
        Tensor<with_token, T> joined;
        Tensor<InShape, T> merged;
        typename LinearLayer<with_token, channels, false, T>::Cache merge;
        typename LayerNormLayer<InShape, T>::Cache norm;
    };

    void init(Rng& rng)
    {
        fill_truncated_normal(merge.weight.value, rng, T(0), T(0.02), T(-2), T(2));
        norm.init(rng);
    }

    void forward(const Tensor<InShape, T>& x, T direction, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        c.joined.resize(x.batch());
        for (std::size_t r = 0; r < x.batch() * rows; ++r) {
            std::copy_n(x.data() + r * channels, channels, c.joined.data() + r * (channels + 1));
            c.joined[r * (channels + 1) + channels] = direction;
        }
        merge.forward(c.joined, c.merged, c.merge, ctx);
        norm.forward(c.merged, y, c.norm, ctx);
    }

    void backward(const Tensor<InShape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<InShape, T>& dx, Cache& c, Context& ctx)
    {
        Workspace::Frame frame;  // this call's gradients
        auto dmerged = frame.take<InShape, T>(x.batch());
        auto djoined = frame.take<with_token, T>(x.batch());
        norm.backward(c.merged, y, dy, dmerged, c.norm, ctx);
        merge.backward(c.joined, c.merged, dmerged, djoined, c.merge, ctx);
        dx.resize(x.batch());
        for (std::size_t r = 0; r < x.batch() * rows; ++r)
            std::copy_n(djoined.data() + r * (channels + 1), channels, dx.data() + r * channels);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        merge.visit_parameters(prefixed("merge", f));
        norm.visit_parameters(prefixed("norm", f));
    }
};

}  // namespace parallax
