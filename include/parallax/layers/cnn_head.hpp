// parallax/layers/cnn_head.hpp: the CNN U-Net's output head, Conv 1x1 (with bias) -> Sigmoid.
//
// Shape<H, W, C> -> Shape<H, W, Out> (Out = 3, an RGB image in (0, 1)): the thesis code's
// `Conv = nn.Conv2d(filters[0], out_ch, 1)` followed by its sigmoid (SPEC §1.4). Parameters "weight"
// (Out, 1, 1, C) and "bias" (Out); the nets name the head "Conv", so they read "Conv.weight".
//   CnnHead<3>::bind<Shape<64, 64, 56>> head;   // -> Shape<64, 64, 3>
//   head.forward(d2, image, cache, ctx);
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/core/workspace.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/conv2d.hpp"

#include <cstdint>

namespace parallax {

template <ShapeType InShape, std::size_t OutChannels = 3, class T = float>
struct CnnHeadLayer {
    static_assert(InShape::rank == 3, "parallax::CnnHead: the input must be an image Shape<H, W, C> (channels last)");
    using in_shape = InShape;
    using out_shape = with_last<InShape, OutChannels>;
    using value_type = T;
    static constexpr std::size_t out_channels = OutChannels;
    static constexpr std::uint32_t version = 1;
    using Conv = Conv2dLayer<InShape, OutChannels, 1, 1, 0, true, T>;

    Conv conv;  // (Out, 1, 1, C)

    struct Cache {
        typename Conv::Cache conv;
    };

    void init(Rng& rng) { conv.init(rng); }

    // The logits go straight into y and the sigmoid runs in place: backward needs only y.
    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        conv.forward(x, y, c.conv, ctx);
        kernels::for_blocks(ctx.pool, y.size(), kernels::parallel_grain,
                            [&](std::size_t b, std::size_t e) { kernels::sigmoid_forward(y.data() + b, y.data() + b, e - b); });
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& c, Context& ctx)
    {
        PARALLAX_ASSERT(y.batch() == x.batch() && dy.batch() == x.batch(),
                        "parallax::CnnHead: backward needs the output of a forward on the same batch");
        Workspace::Frame frame;
        auto dz = frame.take<out_shape, T>(x.batch());  // d loss / d (pre-sigmoid logits)
        kernels::for_blocks(ctx.pool, y.size(), kernels::parallel_grain, [&](std::size_t b, std::size_t e) {
            kernels::sigmoid_backward(y.data() + b, dy.data() + b, dz.data() + b, e - b);
        });
        conv.backward(x, y, dz, dx, c.conv, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        conv.visit_parameters(f);
    }
};

template <std::size_t OutChannels = 3>
struct CnnHead {
    template <ShapeType InShape, class T = float>
    using bind = CnnHeadLayer<InShape, OutChannels, T>;
};

}  // namespace parallax
