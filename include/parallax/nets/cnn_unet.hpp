// parallax/nets/cnn_unet.hpp: the thesis's CNN (U-Net) view-synthesis net, `U_Net` (SPEC §1.4, §1.5).
//
// Shape<H, W, 3> image in [0, 1] -> Shape<H, W, 3> predicted other view (sigmoid), H and W multiples
// of 16. Encoder Conv1..Conv5 (ConvBlocks of Base * {1, 2, 4, 8, 16}, max-pool between), direction
// token after Conv5, decoder Up5..Up2 (UpConv) each followed by cat((e_k, up)) and Up_conv (ConvBlock),
// head Conv 1x1 + sigmoid. Names are the thesis code's state_dict names (Conv1.conv.0.weight, Up5.up.1.weight,
// image_identity_merge.merge.weight, Conv.bias, ...), so its checkpoints load with io::load_safetensors.
//   parallax::CnnUNetPaper<parallax::Shape<64, 64, 3>> net;   // 56 base channels, 27,242,827 parameters
//   net.forward(left, 0.f, right_pred, cache, ctx);           // direction 0: left -> right
#pragma once

#include "parallax/layers/cnn_head.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/token_inject.hpp"
#include "parallax/nets/detail/cnn_parts.hpp"

#include <cstdint>

namespace parallax {

template <ShapeType InShape, std::size_t Base, class T = float>
struct CnnUNet {
    static_assert(InShape::rank == 3 && InShape::dim(2) == 3, "parallax::CnnUNet: the input must be an RGB image Shape<H, W, 3>");
    static_assert(InShape::rank != 3 || (InShape::dim(0) % 16 == 0 && InShape::dim(1) % 16 == 0),
                  "parallax::CnnUNet: the input height and width must be divisible by 16 (four 2x2 max-pools); "
                  "resize or pad the images, e.g. 96x320 to 96x384 as the thesis does");
    static_assert(Base > 0, "parallax::CnnUNet: Base (the first level's channels) must be > 0");

    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::size_t base = Base;
    static constexpr std::uint32_t version = 1;

    using Encoder = detail::CnnEncoder<detail::cnn_safe_shape<InShape>, Base, T>;
    using bottleneck_shape = typename Encoder::e5_shape;  // (H/16, W/16, 16 Base)
    using Token = TokenInjectLayer<bottleneck_shape, T>;
    using Level5 = detail::CnnUpLevel<bottleneck_shape, 8 * Base, true, T>;
    using Level4 = detail::CnnUpLevel<typename Encoder::e4_shape, 4 * Base, true, T>;
    using Level3 = detail::CnnUpLevel<typename Encoder::e3_shape, 2 * Base, true, T>;
    using Level2 = detail::CnnUpLevel<typename Encoder::e2_shape, Base, true, T>;
    using Head = CnnHeadLayer<typename Encoder::e1_shape, 3, T>;

    // What the decoder reads: the bottleneck before the direction token (SPEC §1.6) and the four skips.
    struct Latent {
        Tensor<bottleneck_shape, T> bottleneck;      // e5 (H/16, W/16, 16 Base)
        Tensor<typename Encoder::e4_shape, T> skip4; // e4 (H/8, W/8, 8 Base)
        Tensor<typename Encoder::e3_shape, T> skip3; // e3 (H/4, W/4, 4 Base)
        Tensor<typename Encoder::e2_shape, T> skip2; // e2 (H/2, W/2, 2 Base)
        Tensor<typename Encoder::e1_shape, T> skip1; // e1 (H, W, Base)
        static constexpr std::size_t feature_size = bottleneck_shape::size + Encoder::e4_shape::size + Encoder::e3_shape::size
                                                  + Encoder::e2_shape::size + Encoder::e1_shape::size;

        std::size_t batch() const noexcept { return bottleneck.batch(); }
        // f(name, tensor) in feature order: bottleneck, then the skips from deep to shallow.
        template <class F>
        void visit(F&& f) { visit_all(*this, f); }
        template <class F>
        void visit(F&& f) const { visit_all(*this, f); }

    private:
        template <class Self, class F>
        static void visit_all(Self& z, F& f)
        {
            f(std::string_view("bottleneck"), z.bottleneck);
            f(std::string_view("skip4"), z.skip4);
            f(std::string_view("skip3"), z.skip3);
            f(std::string_view("skip2"), z.skip2);
            f(std::string_view("skip1"), z.skip1);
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
        Tensor<bottleneck_shape, T> t5, dt5, de5;             // token output and gradients
        Tensor<typename Level5::out_shape, T> dec5, ddec5;    // (H/8, W/8, 8 Base)
        Tensor<typename Level4::out_shape, T> dec4, ddec4;    // (H/4, W/4, 4 Base)
        Tensor<typename Level3::out_shape, T> dec3, ddec3;    // (H/2, W/2, 2 Base)
        Tensor<typename Level2::out_shape, T> dec2, ddec2;    // (H, W, Base)
        Tensor<typename Encoder::e4_shape, T> dskip4;
        Tensor<typename Encoder::e3_shape, T> dskip3;
        Tensor<typename Encoder::e2_shape, T> dskip2;
        Tensor<typename Encoder::e1_shape, T> dskip1;
        bool from_forward = false;  // backward needs the activations forward() left here
    };

    Encoder encoder;            // Conv1..Conv5
    Token image_identity_merge; // direction token
    Level5 level5;              // Up5, Up_conv5
    Level4 level4;              // Up4, Up_conv4
    Level3 level3;              // Up3, Up_conv3
    Level2 level2;              // Up2, Up_conv2
    Head head;                  // Conv

    // PyTorch's default initialisation everywhere (the thesis's U_Net has no init of its own):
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
        encoder.forward(image, z.skip1, z.skip2, z.skip3, z.skip4, z.bottleneck, c.encoder, ctx);
    }

    // direction: 0 = left -> right, 1 = right -> left, one value for the whole batch.
    void decode(const Latent& z, T direction, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        c.from_forward = false;
        image_identity_merge.forward(z.bottleneck, direction, c.t5, c.token, ctx);
        level5.forward(c.t5, &z.skip4, c.dec5, c.level5, ctx);
        level4.forward(c.dec5, &z.skip3, c.dec4, c.level4, ctx);
        level3.forward(c.dec4, &z.skip2, c.dec3, c.level3, ctx);
        level2.forward(c.dec3, &z.skip1, c.dec2, c.level2, ctx);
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
                        "parallax::CnnUNet: backward needs the cache of a forward() on the same batch");
        (void)direction;  // the token's cache holds it
        const Latent& z = c.latent;
        head.backward(c.dec2, y, dy, c.ddec2, c.head, ctx);
        level2.backward(c.dec3, c.dec2, c.ddec2, c.ddec3, &c.dskip1, c.level2, ctx);
        level3.backward(c.dec4, c.dec3, c.ddec3, c.ddec4, &c.dskip2, c.level3, ctx);
        level4.backward(c.dec5, c.dec4, c.ddec4, c.ddec5, &c.dskip3, c.level4, ctx);
        level5.backward(c.t5, c.dec5, c.ddec5, c.dt5, &c.dskip4, c.level5, ctx);
        image_identity_merge.backward(z.bottleneck, c.t5, c.dt5, c.de5, c.token, ctx);
        encoder.backward(image, z.skip1, z.skip2, z.skip3, z.skip4, z.bottleneck, c.de5, &c.dskip1, &c.dskip2, &c.dskip3,
                         &c.dskip4, c.encoder, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        encoder.visit_parameters(f);
        image_identity_merge.visit_parameters(prefixed("image_identity_merge", f));
        level5.visit_parameters(f, "Up5", "Up_conv5");
        level4.visit_parameters(f, "Up4", "Up_conv4");
        level3.visit_parameters(f, "Up3", "Up_conv3");
        level2.visit_parameters(f, "Up2", "Up_conv2");
        head.visit_parameters(prefixed("Conv", f));
    }
    template <class F>
    void visit_buffers(F&& f)
    {
        encoder.visit_buffers(f);
        level5.visit_buffers(f, "Up5", "Up_conv5");
        level4.visit_buffers(f, "Up4", "Up_conv4");
        level3.visit_buffers(f, "Up3", "Up_conv3");
        level2.visit_buffers(f, "Up2", "Up_conv2");
    }
};

// Decision 2: the thesis's 56 base channels, and a CPU-sized preset for the RL experiments.
template <ShapeType InShape>
using CnnUNetPaper = CnnUNet<InShape, 56>;
template <ShapeType InShape>
using CnnUNetCpu = CnnUNet<InShape, 16>;

}  // namespace parallax
