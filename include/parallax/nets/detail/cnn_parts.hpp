// parallax/nets/detail/cnn_parts.hpp: the pieces CnnUNet and CnnEncoderDecoder share (SPEC §1.4).
//
// CnnEncoder: Conv1..Conv5 (ConvBlocks of Base * {1, 2, 4, 8, 16} channels) with a 2x2 max-pool
// before each of Conv2..Conv5; it writes e1..e5 where the caller says (a U-Net keeps e1..e4 as its
// skips in the Latent, an encoder-decoder in its cache). CnnUpLevel: one decoder level, UpConv then
// a ConvBlock, with the skip concatenated in between as `cat((skip, up))` when the net has skips.
// Implementation detail of nets/cnn_unet.hpp and nets/cnn_encoder_decoder.hpp.
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/core/workspace.hpp"
#include "parallax/layers/concat.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/conv_block.hpp"
#include "parallax/layers/max_pool2d.hpp"
#include "parallax/layers/up_conv.hpp"

#include <cstddef>
#include <string_view>
#include <type_traits>

namespace parallax::detail {

// Height and width must be multiples of 16 (four 2x2 pools). The nets build their layers on this
// shape, which is the input when it is valid and a harmless stand-in when it is not, so a bad size
// gives one readable static_assert instead of a cascade of shape errors from deep inside.
template <class InShape>
inline constexpr bool cnn_input_ok = InShape::rank == 3 && InShape::dim(0) % 16 == 0 && InShape::dim(1) % 16 == 0
                                     && InShape::dim(2) == 3;
template <class InShape>
using cnn_safe_shape = std::conditional_t<cnn_input_ok<InShape>, InShape, Shape<16, 16, 3>>;

template <ShapeType InShape, std::size_t Base, class T>
struct CnnEncoder {
    static constexpr std::size_t height = InShape::dim(0), width = InShape::dim(1);
    using e1_shape = Shape<height, width, Base>;
    using e2_shape = Shape<height / 2, width / 2, 2 * Base>;
    using e3_shape = Shape<height / 4, width / 4, 4 * Base>;
    using e4_shape = Shape<height / 8, width / 8, 8 * Base>;
    using e5_shape = Shape<height / 16, width / 16, 16 * Base>;

    using Conv1 = ConvBlockLayer<InShape, Base, T>;
    using Pool1 = MaxPool2dLayer<e1_shape, 2, 2, T>;
    using Conv2 = ConvBlockLayer<typename Pool1::out_shape, 2 * Base, T>;
    using Pool2 = MaxPool2dLayer<e2_shape, 2, 2, T>;
    using Conv3 = ConvBlockLayer<typename Pool2::out_shape, 4 * Base, T>;
    using Pool3 = MaxPool2dLayer<e3_shape, 2, 2, T>;
    using Conv4 = ConvBlockLayer<typename Pool3::out_shape, 8 * Base, T>;
    using Pool4 = MaxPool2dLayer<e4_shape, 2, 2, T>;
    using Conv5 = ConvBlockLayer<typename Pool4::out_shape, 16 * Base, T>;
    static_assert(check_same_shape<CnnEncoder, e5_shape, typename Conv5::out_shape>());

    Conv1 conv1;
    Conv2 conv2;
    Conv3 conv3;
    Conv4 conv4;
    Conv5 conv5;
    Pool1 pool1;
    Pool2 pool2;
    Pool3 pool3;
    Pool4 pool4;

    struct Cache {
        typename Conv1::Cache conv1;
        typename Conv2::Cache conv2;
        typename Conv3::Cache conv3;
        typename Conv4::Cache conv4;
        typename Conv5::Cache conv5;
        typename Pool1::Cache pool1;
        typename Pool2::Cache pool2;
        typename Pool3::Cache pool3;
        typename Pool4::Cache pool4;
        Tensor<typename Pool1::out_shape, T> p1;  // (H/2, W/2, Base)
        Tensor<typename Pool2::out_shape, T> p2;  // (H/4, W/4, 2 Base)
        Tensor<typename Pool3::out_shape, T> p3;  // (H/8, W/8, 4 Base)
        Tensor<typename Pool4::out_shape, T> p4;  // (H/16, W/16, 8 Base)
    };

    void init(Rng& rng)
    {
        Rng r1 = rng.split(1), r2 = rng.split(2), r3 = rng.split(3), r4 = rng.split(4), r5 = rng.split(5);
        conv1.init(r1);
        conv2.init(r2);
        conv3.init(r3);
        conv4.init(r4);
        conv5.init(r5);
    }

    void forward(const Tensor<InShape, T>& image, Tensor<e1_shape, T>& e1, Tensor<e2_shape, T>& e2, Tensor<e3_shape, T>& e3,
                 Tensor<e4_shape, T>& e4, Tensor<e5_shape, T>& e5, Cache& c, Context& ctx) const
    {
        conv1.forward(image, e1, c.conv1, ctx);
        pool1.forward(e1, c.p1, c.pool1, ctx);
        conv2.forward(c.p1, e2, c.conv2, ctx);
        pool2.forward(e2, c.p2, c.pool2, ctx);
        conv3.forward(c.p2, e3, c.conv3, ctx);
        pool3.forward(e3, c.p3, c.pool3, ctx);
        conv4.forward(c.p3, e4, c.conv4, ctx);
        pool4.forward(e4, c.p4, c.pool4, ctx);
        conv5.forward(c.p4, e5, c.conv5, ctx);
    }

    // de5 = d loss / d e5; dskip1..4 (null without skips) are the gradients that reach e1..e4 from
    // the decoder, added to what flows back through the pools.
    void backward(const Tensor<InShape, T>& image, const Tensor<e1_shape, T>& e1, const Tensor<e2_shape, T>& e2,
                  const Tensor<e3_shape, T>& e3, const Tensor<e4_shape, T>& e4, const Tensor<e5_shape, T>& e5,
                  const Tensor<e5_shape, T>& de5, const Tensor<e1_shape, T>* dskip1, const Tensor<e2_shape, T>* dskip2,
                  const Tensor<e3_shape, T>* dskip3, const Tensor<e4_shape, T>* dskip4, Cache& c, Context& ctx)
    {
        const std::size_t n = image.batch();
        Workspace::Frame frame;  // this call's gradients
        auto dp4 = frame.take<typename Pool4::out_shape, T>(n);
        auto dp3 = frame.take<typename Pool3::out_shape, T>(n);
        auto dp2 = frame.take<typename Pool2::out_shape, T>(n);
        auto dp1 = frame.take<typename Pool1::out_shape, T>(n);
        auto de4 = frame.take<e4_shape, T>(n);
        auto de3 = frame.take<e3_shape, T>(n);
        auto de2 = frame.take<e2_shape, T>(n);
        auto de1 = frame.take<e1_shape, T>(n);
        conv5.backward(c.p4, e5, de5, dp4, c.conv5, ctx);
        pool4.backward(e4, c.p4, dp4, de4, c.pool4, ctx);
        add_skip(de4, dskip4, ctx);
        conv4.backward(c.p3, e4, de4, dp3, c.conv4, ctx);
        pool3.backward(e3, c.p3, dp3, de3, c.pool3, ctx);
        add_skip(de3, dskip3, ctx);
        conv3.backward(c.p2, e3, de3, dp2, c.conv3, ctx);
        pool2.backward(e2, c.p2, dp2, de2, c.pool2, ctx);
        add_skip(de2, dskip2, ctx);
        conv2.backward(c.p1, e2, de2, dp1, c.conv2, ctx);
        pool1.backward(e1, c.p1, dp1, de1, c.pool1, ctx);
        add_skip(de1, dskip1, ctx);
        conv1.backward_parameters(image, e1, de1, c.conv1, ctx);  // the image needs no gradient
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        conv1.visit_parameters(prefixed("Conv1", f));
        conv2.visit_parameters(prefixed("Conv2", f));
        conv3.visit_parameters(prefixed("Conv3", f));
        conv4.visit_parameters(prefixed("Conv4", f));
        conv5.visit_parameters(prefixed("Conv5", f));
    }
    template <class F>
    void visit_buffers(F&& f)
    {
        conv1.visit_buffers(prefixed("Conv1", f));
        conv2.visit_buffers(prefixed("Conv2", f));
        conv3.visit_buffers(prefixed("Conv3", f));
        conv4.visit_buffers(prefixed("Conv4", f));
        conv5.visit_buffers(prefixed("Conv5", f));
    }

private:
    template <class S>
    static void add_skip(Tensor<S, T>& d, const Tensor<S, T>* dskip, Context& ctx)
    {
        if (!dskip) return;
        PARALLAX_ASSERT(dskip->batch() == d.batch(), "parallax::CnnEncoder: a skip gradient holds another batch");
        kernels::for_blocks(ctx.pool, d.size(), kernels::parallel_grain,
                            [&](std::size_t b, std::size_t e) { kernels::add(d.data() + b, dskip->data() + b, d.data() + b, e - b); });
    }
};

// One decoder level: InShape (h, w, C) -> (2h, 2w, Out). With Skip: up = UpConv<Out>, then
// cat((skip, up)) to 2 Out channels (encoder first, SPEC §1.4), then ConvBlock<Out> (the U-Net's
// Up_conv). Without: UpConv<Out>, then ConvBlock<Out> keeping Out channels (the ED's Small_conv).
template <ShapeType InShape, std::size_t Out, bool Skip, class T>
struct CnnUpLevel {
    using Up = UpConvLayer<InShape, Out, T>;
    using up_shape = typename Up::out_shape;  // (2h, 2w, Out), also the skip's shape
    using skip_shape = up_shape;
    using Cat = ConcatLayer<skip_shape, up_shape, T>;
    using conv_in_shape = std::conditional_t<Skip, typename Cat::out_shape, up_shape>;
    using Conv = ConvBlockLayer<conv_in_shape, Out, T>;
    using in_shape = InShape;
    using out_shape = typename Conv::out_shape;

    Up up;
    Cat cat;
    Conv conv;

    struct Cache {
        typename Up::Cache up;
        typename Conv::Cache conv;
        Tensor<up_shape, T> u;              // (2h, 2w, Out)
        Tensor<conv_in_shape, T> joined;    // (2h, 2w, 2 Out) with a skip; unused without
    };

    void init(Rng& rng)
    {
        Rng a = rng.split(0), b = rng.split(1);
        up.init(a);
        conv.init(b);
    }

    void forward(const Tensor<InShape, T>& x, const Tensor<skip_shape, T>* skip, Tensor<out_shape, T>& y, Cache& c,
                 Context& ctx) const
    {
        up.forward(x, c.u, c.up, ctx);
        if constexpr (Skip) {
            PARALLAX_ASSERT(skip != nullptr, "parallax::CnnUpLevel: a U-Net level needs its skip");
            cat.forward(*skip, c.u, c.joined, ctx);
            conv.forward(c.joined, y, c.conv, ctx);
        } else {
            conv.forward(c.u, y, c.conv, ctx);
        }
    }

    // dx = d loss / d x; with a skip, dskip = d loss / d skip (written, not accumulated).
    void backward(const Tensor<InShape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<InShape, T>& dx, Tensor<skip_shape, T>* dskip, Cache& c, Context& ctx)
    {
        Workspace::Frame frame;  // this call's gradients
        auto du = frame.take<up_shape, T>(x.batch());
        if constexpr (Skip) {
            PARALLAX_ASSERT(dskip != nullptr, "parallax::CnnUpLevel: a U-Net level needs somewhere to put the skip's gradient");
            auto dj = frame.take<conv_in_shape, T>(x.batch());
            conv.backward(c.joined, y, dy, dj, c.conv, ctx);
            cat.backward(dj, *dskip, du, ctx);
        } else {
            conv.backward(c.u, y, dy, du, c.conv, ctx);
        }
        up.backward(x, c.u, du, dx, c.up, ctx);
    }

    template <class F>
    void visit_parameters(F&& f, std::string_view up_name, std::string_view conv_name)
    {
        up.visit_parameters(prefixed(up_name, f));
        conv.visit_parameters(prefixed(conv_name, f));
    }
    template <class F>
    void visit_buffers(F&& f, std::string_view up_name, std::string_view conv_name)
    {
        up.visit_buffers(prefixed(up_name, f));
        conv.visit_buffers(prefixed(conv_name, f));
    }
};

}  // namespace parallax::detail
