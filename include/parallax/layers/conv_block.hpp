// parallax/layers/conv_block.hpp: the CNN U-Net's double convolution, [Conv 3x3 -> BatchNorm -> ReLU] x 2.
//
// Shape<H, W, C> -> Shape<H, W, Out>; both convs 3x3, stride 1, padding 1, with bias (SPEC §1.4,
// the thesis code's `conv_block(i, o)`). Names as its nn.Sequential `conv`: "conv.0.*" and "conv.3.*"
// are the convs, "conv.1.*" and "conv.4.*" the norms (with running_mean / running_var buffers).
//   ConvBlock<56>::bind<Shape<64, 64, 3>> block;   // -> Shape<64, 64, 56>
//   block.forward(x, y, cache, ctx);                // ctx.mode picks batch or running BN statistics
#pragma once

#include "parallax/core/workspace.hpp"
#include "parallax/layers/batch_norm2d.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/conv2d.hpp"
#include "parallax/layers/detail/relu_in_place.hpp"

#include <cstdint>

namespace parallax {

template <ShapeType InShape, std::size_t OutChannels, class T = float>
struct ConvBlockLayer {
    static_assert(InShape::rank == 3, "parallax::ConvBlock: the input must be an image Shape<H, W, C> (channels last)");
    static_assert(OutChannels > 0, "parallax::ConvBlock: the number of output channels must be > 0");
    using in_shape = InShape;
    using out_shape = with_last<InShape, OutChannels>;
    using value_type = T;
    static constexpr std::size_t out_channels = OutChannels;
    static constexpr std::uint32_t version = 1;
    using Conv0 = Conv2dLayer<InShape, OutChannels, 3, 1, 1, true, T>;
    using Conv3 = Conv2dLayer<out_shape, OutChannels, 3, 1, 1, true, T>;
    using Norm = BatchNorm2dLayer<out_shape, T>;

    Conv0 conv0;  // "conv.0": (Out, 3, 3, C)
    Norm norm1;   // "conv.1": (Out)
    Conv3 conv3;  // "conv.3": (Out, 3, 3, Out)
    Norm norm4;   // "conv.4": (Out)

    struct Cache {
        typename Conv0::Cache conv0;
        typename Norm::Cache norm1, norm4;
        typename Conv3::Cache conv3;
        Tensor<out_shape, T> c0, r2, c3;  // (H, W, Out): conv0 out, ReLU(BN1) (conv3's input), conv3 out
    };

    void init(Rng& rng)
    {
        Rng a = rng.split(0), b = rng.split(1);
        conv0.init(a);
        norm1.init(a);
        conv3.init(b);
        norm4.init(b);
    }

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        conv0.forward(x, c.c0, c.conv0, ctx);
        norm1.forward(c.c0, c.r2, c.norm1, ctx);
        detail::relu_in_place(c.r2, ctx.pool);
        conv3.forward(c.r2, c.c3, c.conv3, ctx);
        norm4.forward(c.c3, y, c.norm4, ctx);
        detail::relu_in_place(y, ctx.pool);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& c, Context& ctx)
    {
        Workspace::Frame frame;  // this call's gradients
        auto d2 = backward_to_conv0(x, y, dy, c, frame, ctx);
        conv0.backward(x, c.c0, d2, dx, c.conv0, ctx);
    }

    // backward without dx: for a net's first layer, whose input (the image) needs no gradient.
    void backward_parameters(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                             Cache& c, Context& ctx)
    {
        Workspace::Frame frame;
        auto d2 = backward_to_conv0(x, y, dy, c, frame, ctx);
        conv0.backward_parameters(x, c.c0, d2, c.conv0, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        conv0.visit_parameters(prefixed("conv.0", f));
        norm1.visit_parameters(prefixed("conv.1", f));
        conv3.visit_parameters(prefixed("conv.3", f));
        norm4.visit_parameters(prefixed("conv.4", f));
    }
    template <class F>
    void visit_buffers(F&& f)
    {
        norm1.visit_buffers(prefixed("conv.1", f));
        norm4.visit_buffers(prefixed("conv.4", f));
    }

private:
    // Everything down to conv0's output gradient, left in c.d2.
    // Returns d loss / d conv0's output, taken from `frame`.
    Tensor<out_shape, T> backward_to_conv0(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                                           Cache& c, Workspace::Frame& frame, Context& ctx)
    {
        PARALLAX_ASSERT(c.c3.batch() == x.batch() && y.batch() == x.batch() && dy.batch() == x.batch(),
                        "parallax::ConvBlock: backward needs the cache and output of a forward on the same batch");
        auto d1 = frame.take<out_shape, T>(x.batch()), d2 = frame.take<out_shape, T>(x.batch());
        detail::relu_backward_from_output(y, dy, d1, ctx.pool);
        norm4.backward(c.c3, y, d1, d2, c.norm4, ctx);
        conv3.backward(c.r2, c.c3, d2, d1, c.conv3, ctx);
        detail::relu_backward_from_output(c.r2, d1, d1, ctx.pool);
        norm1.backward(c.c0, c.r2, d1, d2, c.norm1, ctx);
        return d2;
    }
};

template <std::size_t OutChannels>
struct ConvBlock {
    template <ShapeType InShape, class T = float>
    using bind = ConvBlockLayer<InShape, OutChannels, T>;
};

}  // namespace parallax
