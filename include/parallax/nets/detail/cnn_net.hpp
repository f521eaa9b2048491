// parallax/nets/detail/cnn_net.hpp: the thesis's two CNN view-synthesis nets as one template
// (SPEC §1.4, §1.5); Skips picks `U_Net` (nets/cnn_unet.hpp) or `U_Net_NoSkip` (nets/cnn_encoder_decoder.hpp).
//
// Encoder Conv1..Conv5 (ConvBlocks of Base * {1, 2, 4, 8, 16}, max-pool between), the direction token
// after Conv5, decoder levels 5..2, each UpConv then a ConvBlock: the U-Net concatenates (e_k, up) in
// between (Up_conv_k), the encoder-decoder keeps the channel count (Small_conv_k); head Conv 1x1 + sigmoid.
// Names are the thesis code's state_dict names, so its checkpoints load with io::load_safetensors.
#pragma once

#include "parallax/core/workspace.hpp"
#include "parallax/layers/cnn_head.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/token_inject.hpp"
#include "parallax/nets/detail/cnn_parts.hpp"

#include <cstdint>
#include <string_view>
#include <type_traits>

namespace parallax::detail {

template <ShapeType InShape, std::size_t Base, bool Skips, class T>
struct CnnNet {
    // One assert per net name, so the message names the type the user wrote.
    static constexpr bool rgb = InShape::rank == 3 && InShape::dim(2) == 3;
    static_assert(!Skips || rgb, "parallax::CnnUNet: the input must be an RGB image Shape<H, W, 3>");
    static_assert(Skips || rgb, "parallax::CnnEncoderDecoder: the input must be an RGB image Shape<H, W, 3>");
    static constexpr bool sides_fit = !rgb || (InShape::dim(0) % 16 == 0 && InShape::dim(1) % 16 == 0);
    static_assert(!Skips || sides_fit, "parallax::CnnUNet: the input height and width must be divisible by 16 (four 2x2 max-pools); "
                                       "resize or pad the images, e.g. 96x320 to 96x384 as the thesis does");
    static_assert(Skips || sides_fit, "parallax::CnnEncoderDecoder: the input height and width must be divisible by 16 (four 2x2 "
                                      "max-pools); resize or pad the images, e.g. 96x320 to 96x384 as the thesis does");
    static_assert(Base > 0, "parallax::CnnUNet / CnnEncoderDecoder: Base (the first level's channels) must be > 0");

    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::size_t base = Base;
    static constexpr bool has_skips = Skips;
    static constexpr std::uint32_t version = 1;

    using Encoder = CnnEncoder<cnn_safe_shape<InShape>, Base, T>;
    using e1_shape = typename Encoder::e1_shape;  // (H, W, Base)
    using e2_shape = typename Encoder::e2_shape;  // (H/2, W/2, 2 Base)
    using e3_shape = typename Encoder::e3_shape;  // (H/4, W/4, 4 Base)
    using e4_shape = typename Encoder::e4_shape;  // (H/8, W/8, 8 Base)
    using bottleneck_shape = typename Encoder::e5_shape;  // (H/16, W/16, 16 Base)
    using Token = TokenInjectLayer<bottleneck_shape, T>;
    using Level5 = CnnUpLevel<bottleneck_shape, 8 * Base, Skips, T>;
    using Level4 = CnnUpLevel<typename Level5::out_shape, 4 * Base, Skips, T>;
    using Level3 = CnnUpLevel<typename Level4::out_shape, 2 * Base, Skips, T>;
    using Level2 = CnnUpLevel<typename Level3::out_shape, Base, Skips, T>;
    using Head = CnnHeadLayer<typename Level2::out_shape, 3, T>;
    static_assert(std::is_same_v<typename Level2::out_shape, e1_shape>, "each decoder level mirrors an encoder level");

    // What the decoder reads: the bottleneck before the direction token (SPEC §1.6) and, for the U-Net,
    // the four skips; the encoder-decoder's skip tensors stay empty and are not features.
    struct Latent {
        Tensor<bottleneck_shape, T> bottleneck;  // e5
        Tensor<e4_shape, T> skip4;
        Tensor<e3_shape, T> skip3;
        Tensor<e2_shape, T> skip2;
        Tensor<e1_shape, T> skip1;
        static constexpr std::size_t feature_size =
            bottleneck_shape::size + (Skips ? e4_shape::size + e3_shape::size + e2_shape::size + e1_shape::size : 0);

        std::size_t batch() const noexcept { return bottleneck.batch(); }
        // f(name, tensor) in feature order: bottleneck, then the U-Net's skips from deep to shallow.
        template <class F>
        void visit(F&& f) { visit_all(*this, f); }
        template <class F>
        void visit(F&& f) const { visit_all(*this, f); }

    private:
        template <class Self, class F>
        static void visit_all(Self& z, F& f)
        {
            f(std::string_view("bottleneck"), z.bottleneck);
            if constexpr (Skips) {
                f(std::string_view("skip4"), z.skip4);
                f(std::string_view("skip3"), z.skip3);
                f(std::string_view("skip2"), z.skip2);
                f(std::string_view("skip1"), z.skip1);
            }
        }
    };

    struct Cache {
        Latent latent;  // forward()'s encoder output
        typename Encoder::Cache encoder;
        typename Token::Cache token;
        typename Level5::Cache level5;
        typename Level4::Cache level4;
        typename Level3::Cache level3;
        typename Level2::Cache level2;
        typename Head::Cache head;
        Tensor<e1_shape, T> e1;  // the encoder-decoder's e1..e4, which only backward reads (empty for the U-Net)
        Tensor<e2_shape, T> e2;
        Tensor<e3_shape, T> e3;
        Tensor<e4_shape, T> e4;
        Tensor<bottleneck_shape, T> t5;           // token output
        Tensor<typename Level5::out_shape, T> dec5;  // (H/8, W/8, 8 Base)
        Tensor<typename Level4::out_shape, T> dec4;  // (H/4, W/4, 4 Base)
        Tensor<typename Level3::out_shape, T> dec3;  // (H/2, W/2, 2 Base)
        Tensor<typename Level2::out_shape, T> dec2;  // (H, W, Base)
        bool from_forward = false;  // backward needs the activations forward() left here
    };

    Encoder encoder;             // Conv1..Conv5
    Token image_identity_merge;  // direction token
    Level5 level5;               // Up5, Up_conv5 | Small_conv5
    Level4 level4;
    Level3 level3;
    Level2 level2;
    Head head;                   // Conv

    // PyTorch's default initialisation everywhere (the thesis's nets have no init of their own):
    // kaiming_uniform(a = sqrt 5) for convs and the token's Linear, BN and LN weight 1 bias 0.
    void init(Rng& rng)
    {
        Rng r0 = rng.split(0), r1 = rng.split(1), r5 = rng.split(5), r4 = rng.split(4), r3 = rng.split(3), r2 = rng.split(2),
            rh = rng.split(6);
        encoder.init(r0);
        image_identity_merge.merge.init(r1);
        image_identity_merge.norm.init(r1);
        level5.init(r5);
        level4.init(r4);
        level3.init(r3);
        level2.init(r2);
        head.init(rh);
    }

    void encode(const Tensor<in_shape, T>& image, Latent& z, Cache& c, Context& ctx) const
    {
        c.from_forward = false;
        encoder.forward(image, Skips ? z.skip1 : c.e1, Skips ? z.skip2 : c.e2, Skips ? z.skip3 : c.e3, Skips ? z.skip4 : c.e4,
                        z.bottleneck, c.encoder, ctx);
    }

    // direction: 0 = left -> right, 1 = right -> left, one value for the whole batch.
    void decode(const Latent& z, T direction, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        c.from_forward = false;
        image_identity_merge.forward(z.bottleneck, direction, c.t5, c.token, ctx);
        level5.forward(c.t5, Skips ? &z.skip4 : nullptr, c.dec5, c.level5, ctx);
        level4.forward(c.dec5, Skips ? &z.skip3 : nullptr, c.dec4, c.level4, ctx);
        level3.forward(c.dec4, Skips ? &z.skip2 : nullptr, c.dec3, c.level3, ctx);
        level2.forward(c.dec3, Skips ? &z.skip1 : nullptr, c.dec2, c.level2, ctx);
        head.forward(c.dec2, y, c.head, ctx);
    }

    void forward(const Tensor<in_shape, T>& image, T direction, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        encode(image, c.latent, c, ctx);
        decode(c.latent, direction, y, c, ctx);
        c.from_forward = true;
    }

    // Accumulates every parameter's gradient; the image's gradient is not needed and not returned.
    void backward(const Tensor<in_shape, T>& image, T direction, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Cache& c, Context& ctx)
    {
        PARALLAX_ASSERT(c.from_forward && c.latent.batch() == image.batch() && y.batch() == image.batch()
                            && dy.batch() == image.batch(),
                        "parallax::CnnUNet / CnnEncoderDecoder: backward needs the cache of a forward() on the same batch");
        (void)direction;  // the token's cache holds it
        Latent& z = c.latent;
        const std::size_t n = image.batch();
        Workspace::Frame frame;  // this call's gradients; the skips' live until the encoder has used them
        auto dskip1 = frame.take<e1_shape, T>(Skips ? n : 0);
        auto dskip2 = frame.take<e2_shape, T>(Skips ? n : 0);
        auto dskip3 = frame.take<e3_shape, T>(Skips ? n : 0);
        auto dskip4 = frame.take<e4_shape, T>(Skips ? n : 0);
        auto de5 = frame.take<bottleneck_shape, T>(n);
        {
            Workspace::Frame decoder;
            auto ddec2 = decoder.take<typename Level2::out_shape, T>(n);
            auto ddec3 = decoder.take<typename Level3::out_shape, T>(n);
            auto ddec4 = decoder.take<typename Level4::out_shape, T>(n);
            auto ddec5 = decoder.take<typename Level5::out_shape, T>(n);
            auto dt5 = decoder.take<bottleneck_shape, T>(n);
            head.backward(c.dec2, y, dy, ddec2, c.head, ctx);
            level2.backward(c.dec3, c.dec2, ddec2, ddec3, Skips ? &dskip1 : nullptr, c.level2, ctx);
            level3.backward(c.dec4, c.dec3, ddec3, ddec4, Skips ? &dskip2 : nullptr, c.level3, ctx);
            level4.backward(c.dec5, c.dec4, ddec4, ddec5, Skips ? &dskip3 : nullptr, c.level4, ctx);
            level5.backward(c.t5, c.dec5, ddec5, dt5, Skips ? &dskip4 : nullptr, c.level5, ctx);
            image_identity_merge.backward(z.bottleneck, c.t5, dt5, de5, c.token, ctx);
        }
        encoder.backward(image, Skips ? z.skip1 : c.e1, Skips ? z.skip2 : c.e2, Skips ? z.skip3 : c.e3, Skips ? z.skip4 : c.e4,
                         z.bottleneck, de5, Skips ? &dskip1 : nullptr, Skips ? &dskip2 : nullptr, Skips ? &dskip3 : nullptr,
                         Skips ? &dskip4 : nullptr, c.encoder, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        encoder.visit_parameters(f);
        image_identity_merge.visit_parameters(prefixed("image_identity_merge", f));
        visit_levels([&](auto& level, std::string_view up, std::string_view conv) { level.visit_parameters(f, up, conv); });
        head.visit_parameters(prefixed("Conv", f));
    }
    template <class F>
    void visit_buffers(F&& f)
    {
        encoder.visit_buffers(f);
        visit_levels([&](auto& level, std::string_view up, std::string_view conv) { level.visit_buffers(f, up, conv); });
    }

private:
    template <class F>
    void visit_levels(F&& f)
    {
        f(level5, "Up5", Skips ? "Up_conv5" : "Small_conv5");
        f(level4, "Up4", Skips ? "Up_conv4" : "Small_conv4");
        f(level3, "Up3", Skips ? "Up_conv3" : "Small_conv3");
        f(level2, "Up2", Skips ? "Up_conv2" : "Small_conv2");
    }
};

}  // namespace parallax::detail
