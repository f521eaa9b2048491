// parallax/layers/up_conv.hpp: the CNN U-Net's up-sampling step, nearest x2 -> Conv 3x3 -> BatchNorm -> ReLU.
//
// Shape<H, W, C> -> Shape<2H, 2W, Out>; the conv is 3x3, stride 1, padding 1, with bias (SPEC §1.4,
// the thesis code's `up_conv(i, o)` with nn.Upsample(scale_factor=2) in its default 'nearest' mode).
// Names as its nn.Sequential `up`: "up.1.*" is the conv, "up.2.*" the norm (index 0 is the Upsample).
//   UpConv<448>::bind<Shape<4, 4, 896>> up;   // -> Shape<8, 8, 448>
//   up.forward(x, y, cache, ctx);
#pragma once

#include "parallax/core/workspace.hpp"
#include "parallax/layers/batch_norm2d.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/conv2d.hpp"
#include "parallax/layers/detail/relu_in_place.hpp"
#include "parallax/layers/upsample.hpp"

#include <cstdint>

namespace parallax {

template <ShapeType InShape, std::size_t OutChannels, class T = float>
struct UpConvLayer {
    static_assert(InShape::rank == 3, "parallax::UpConv: the input must be an image Shape<H, W, C> (channels last)");
    static_assert(OutChannels > 0, "parallax::UpConv: the number of output channels must be > 0");
    using in_shape = InShape;
    using value_type = T;
    using Up = Upsample2xLayer<InShape, T>;
    using up_shape = typename Up::out_shape;  // (2H, 2W, C)
    using out_shape = with_last<up_shape, OutChannels>;
    static constexpr std::size_t out_channels = OutChannels;
    static constexpr std::uint32_t version = 1;
    using Conv = Conv2dLayer<up_shape, OutChannels, 3, 1, 1, true, T>;
    using Norm = BatchNorm2dLayer<out_shape, T>;

    Up upsample;  // "up.0", no parameters
    Conv conv1;   // "up.1": (Out, 3, 3, C)
    Norm norm2;   // "up.2": (Out)

    struct Cache {
        typename Up::Cache upsample;
        typename Conv::Cache conv1;
        typename Norm::Cache norm2;
        Tensor<up_shape, T> u;   // (2H, 2W, C) the upsampled input
        Tensor<out_shape, T> c1; // (2H, 2W, Out) conv out
    };

    void init(Rng& rng)
    {
        conv1.init(rng);
        norm2.init(rng);
    }

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        upsample.forward(x, c.u, c.upsample, ctx);
        conv1.forward(c.u, c.c1, c.conv1, ctx);
        norm2.forward(c.c1, y, c.norm2, ctx);
        detail::relu_in_place(y, ctx.pool);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& c, Context& ctx)
    {
        PARALLAX_ASSERT(c.c1.batch() == x.batch() && y.batch() == x.batch() && dy.batch() == x.batch(),
                        "parallax::UpConv: backward needs the cache and output of a forward on the same batch");
        Workspace::Frame frame;  // this call's gradients
        auto d1 = frame.take<out_shape, T>(x.batch()), d2 = frame.take<out_shape, T>(x.batch());
        auto du = frame.take<up_shape, T>(x.batch());
        detail::relu_backward_from_output(y, dy, d1, ctx.pool);
        norm2.backward(c.c1, y, d1, d2, c.norm2, ctx);
        conv1.backward(c.u, c.c1, d2, du, c.conv1, ctx);
        upsample.backward(x, c.u, du, dx, c.upsample, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        conv1.visit_parameters(prefixed("up.1", f));
        norm2.visit_parameters(prefixed("up.2", f));
    }
    template <class F>
    void visit_buffers(F&& f)
    {
        norm2.visit_buffers(prefixed("up.2", f));
    }
};

template <std::size_t OutChannels>
struct UpConv {
    template <ShapeType InShape, class T = float>
    using bind = UpConvLayer<InShape, OutChannels, T>;
};

}  // namespace parallax
