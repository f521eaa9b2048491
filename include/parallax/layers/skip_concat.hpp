// parallax/layers/skip_concat.hpp: a U-Net skip for token maps: concatenate [decoder, skip], then Linear(2C -> C).
//
// Both inputs Shape<H, W, C>, output Shape<H, W, C>. The order is the thesis code's
// `torch.cat([x, x_downsample[3 - inx]], -1)` (decoder first) followed by `concat_back_dim`
// (Linear with bias) (SPEC §1.2). A binary op: forward(decoder, skip, y), backward(dy, ddecoder, dskip).
//   SkipConcatLayer<Shape<8, 8, 384>> cat;   // parameters "weight" (384, 768), "bias" (384)
#pragma once

#include "parallax/layers/concat.hpp"
#include "parallax/core/workspace.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/linear.hpp"

namespace parallax {

template <ShapeType InShape, class T = float>
struct SkipConcatLayer {
    static constexpr std::size_t channels = InShape::last();
    using in_shape = InShape;
    using cat_shape = with_last<InShape, 2 * channels>;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::uint32_t version = 1;

    ConcatLayer<InShape, InShape, T> cat;
    LinearLayer<cat_shape, channels, true, T> linear;  // (C, 2C)

    struct Cache {
        Tensor<cat_shape, T> joined;
        typename LinearLayer<cat_shape, channels, true, T>::Cache linear;
    };

    void init(Rng& rng)
    {
        fill_truncated_normal(linear.weight.value, rng, T(0), T(0.02), T(-2), T(2));
        linear.bias.value.zero();
    }

    void forward(const Tensor<InShape, T>& decoder, const Tensor<InShape, T>& skip, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        cat.forward(decoder, skip, c.joined, ctx);
        linear.forward(c.joined, y, c.linear, ctx);
    }

    void backward(const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy, Tensor<InShape, T>& ddecoder,
                  Tensor<InShape, T>& dskip, Cache& c, Context& ctx)
    {
        Workspace::Frame frame;  // this call's gradient
        auto djoined = frame.take<cat_shape, T>(y.batch());
        linear.backward(c.joined, y, dy, djoined, c.linear, ctx);
        cat.backward(djoined, ddecoder, dskip, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        linear.visit_parameters(f);
    }
};

}  // namespace parallax
