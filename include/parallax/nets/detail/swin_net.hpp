// parallax/nets/detail/swin_net.hpp: the Swin view-synthesis net, with skips (U-Net) or without (encoder-decoder).
//
// SPEC §1.2 (SwinTransformer_cfg1) and §1.3 (SwinTransformer_wh_skipv2), in the thesis code's order
// and with its state_dict names (patch_embed, layers.i.blocks.j, layers.i.downsample, norm,
// image_identity_merge, layers_up.0, concat_back_dim.i, layers_up.i.blocks.j, layers_up.i.upsample,
// norm_up, up, output, up_linear), so its checkpoints load through io/safetensors.hpp.
// Stages S0..S3 are the token maps at H/P, H/2P, H/4P, H/8P; U-Net skips are the *inputs* of
// encoder stages 0..2 (S0, S1, S2) and the raw image (used by the head).
#pragma once

#include "parallax/layers/concat.hpp"
#include "parallax/layers/conv2d.hpp"
#include "parallax/layers/layer_norm.hpp"
#include "parallax/layers/linear.hpp"
#include "parallax/layers/patch_embed.hpp"
#include "parallax/layers/patch_expand.hpp"
#include "parallax/layers/patch_merge.hpp"
#include "parallax/layers/sigmoid.hpp"
#include "parallax/layers/skip_concat.hpp"
#include "parallax/layers/swin_block.hpp"
#include "parallax/layers/token_inject.hpp"
#include "parallax/nets/sequential.hpp"

#include <array>
#include <string_view>
#include <utility>

namespace parallax {

template <std::size_t... V>
struct Depths {
    static_assert(sizeof...(V) == 4, "parallax::Depths: the Swin nets have exactly 4 stages");
    static constexpr std::array<std::size_t, 4> values{V...};
};
template <std::size_t... V>
struct Heads {
    static_assert(sizeof...(V) == 4, "parallax::Heads: the Swin nets have exactly 4 stages");
    static constexpr std::array<std::size_t, 4> values{V...};
};

namespace detail {

// Does `window` (after Swin's clamp) tile every stage of an H x W input with patch P?
constexpr bool swin_window_fits(std::size_t h, std::size_t w, std::size_t patch, std::size_t window)
{
    if (h % (8 * patch) != 0 || w % (8 * patch) != 0) return false;
    for (std::size_t i = 0; i < 4; ++i) {
        const std::size_t rh = h / (patch << i), rw = w / (patch << i);
        const std::size_t ws = clamped_window(rh, rw, window);
        if (rh % ws != 0 || rw % ws != 0) return false;
    }
    return true;
}

// The thesis's windows: 7 at 224x224, 8 at 64x64 (Decision 8) and 128x384, 6 at 96x384.
constexpr std::size_t default_swin_window(std::size_t h, std::size_t w, std::size_t patch)
{
    for (std::size_t ws : {7, 8, 6, 4})
        if (swin_window_fits(h, w, patch, ws)) return ws;
    return 0;
}

// A stage's blocks: even blocks unshifted, odd blocks shifted by half a window (timm BasicLayer).
template <std::size_t NumHeads, std::size_t Window, class Seq>
struct swin_stage_configs;
template <std::size_t NumHeads, std::size_t Window, std::size_t... J>
struct swin_stage_configs<NumHeads, Window, std::index_sequence<J...>> {
    template <class S, class T>
    using bind = SequentialLayer<S, T, SwinBlock<NumHeads, Window, (J % 2 ? Window / 2 : 0)>...>;
};
template <class S, std::size_t Depth, std::size_t NumHeads, std::size_t Window, class T>
using SwinStage = typename swin_stage_configs<NumHeads, Window, std::make_index_sequence<Depth>>::template bind<S, T>;

template <class Stage, std::size_t... J>
void set_stage_drop_path(Stage& stage, const float* rates, std::index_sequence<J...>)
{
    ((stage.template get<J>().drop_path.rate = rates[J]), ...);
}

template <ShapeType InShape, std::size_t Embed, std::size_t Window, std::size_t Patch, class DepthsT, class HeadsT, bool Skips, class T>
struct SwinNet {
    static_assert(InShape::rank == 3 && InShape::dim(2) == 3, "parallax::SwinUNet: input must be an RGB image Shape<H, W, 3>");
    static_assert(InShape::dim(0) % (8 * Patch) == 0 && InShape::dim(1) % (8 * Patch) == 0,
                  "parallax::SwinUNet: H and W must be multiples of 8 * patch (three 2x2 merges follow the patch embedding)");
    static_assert(swin_window_fits(InShape::dim(0), InShape::dim(1), Patch, Window),
                  "parallax::SwinUNet: the window must tile every stage: H/(P*2^i) and W/(P*2^i) divisible by the window "
                  "for i = 0..3, after the clamp min(H, W) <= window -> window = min(H, W); try window 7 at 224x224, "
                  "8 at 64x64 and 128x384, 6 at 96x384");

    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::size_t height = InShape::dim(0), width = InShape::dim(1);
    static constexpr std::size_t embed = Embed, window = Window, patch = Patch;
    static constexpr bool has_skips = Skips;
    static constexpr auto depths = DepthsT::values;
    static constexpr auto heads = HeadsT::values;

    using S0 = Shape<height / Patch, width / Patch, Embed>;
    using S1 = Shape<height / (2 * Patch), width / (2 * Patch), 2 * Embed>;
    using S2 = Shape<height / (4 * Patch), width / (4 * Patch), 4 * Embed>;
    using S3 = Shape<height / (8 * Patch), width / (8 * Patch), 8 * Embed>;
    using Full = Shape<height, width, Embed>;

    // Encoder (names: patch_embed, layers.i.blocks / layers.i.downsample, norm).
    PatchEmbedLayer<InShape, Embed, Patch, T> patch_embed;
    SwinStage<S0, depths[0], heads[0], Window, T> stage0;
    PatchMergeLayer<S0, 0, T> merge0;
    SwinStage<S1, depths[1], heads[1], Window, T> stage1;
    PatchMergeLayer<S1, 0, T> merge1;
    SwinStage<S2, depths[2], heads[2], Window, T> stage2;
    PatchMergeLayer<S2, 0, T> merge2;
    SwinStage<S3, depths[3], heads[3], Window, T> stage3;
    LayerNormLayer<S3, T> norm;
    // Bottleneck and decoder (image_identity_merge, layers_up.*, concat_back_dim.*, norm_up, up, output, up_linear).
    TokenInjectLayer<S3, T> token;
    PatchExpandLayer<S3, 2, 4 * Embed, T> up0;
    SkipConcatLayer<S2, T> cat1;
    SwinStage<S2, depths[2], heads[2], Window, T> dstage1;
    PatchExpandLayer<S2, 2, 2 * Embed, T> up1;
    SkipConcatLayer<S1, T> cat2;
    SwinStage<S1, depths[1], heads[1], Window, T> dstage2;
    PatchExpandLayer<S1, 2, Embed, T> up2;
    SkipConcatLayer<S0, T> cat3;
    SwinStage<S0, depths[0], heads[0], Window, T> dstage3;
    LayerNormLayer<S0, T> norm_up;
    PatchExpandLayer<S0, Patch, Embed, T> final_expand;
    Conv2dLayer<Full, 3, 1, 1, 0, false, T> output;                  // (3, 1, 1, Embed), no bias
    ConcatLayer<InShape, InShape, T> raw_skip;                        // [prediction, raw image] (U-Net only)
    LinearLayer<Shape<height, width, 6>, 3, true, T> up_linear;      // (3, 6)  (U-Net only)
    SigmoidLayer<InShape, T> sigmoid;

    // What the encoder hands to the decoder; for RL, the features (SPEC §1.6).
    struct Latent {
        Tensor<S3, T> bottleneck;  // after norm, before the token
        Tensor<S0, T> skip1;       // U-Net only: input of stage 0 (the patch embedding)
        Tensor<S1, T> skip2;       // input of stage 1
        Tensor<S2, T> skip3;       // input of stage 2
        Tensor<InShape, T> image;  // the raw image, for the head's skip
        static constexpr std::size_t feature_size = Skips ? S3::size + S0::size + S1::size + S2::size + InShape::size : S3::size;

        std::size_t batch() const noexcept { return bottleneck.batch(); }
        // f(name, tensor) in feature order: bottleneck, then the U-Net's skips from deep to shallow and the image.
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
                f(std::string_view("skip3"), z.skip3);
                f(std::string_view("skip2"), z.skip2);
                f(std::string_view("skip1"), z.skip1);
                f(std::string_view("image"), z.image);
            }
        }
    };

    struct Cache {
        Latent latent;
        typename decltype(patch_embed)::Cache c_embed;
        typename decltype(stage0)::Cache c_s0;
        typename decltype(stage1)::Cache c_s1;
        typename decltype(stage2)::Cache c_s2;
        typename decltype(stage3)::Cache c_s3;
        typename decltype(merge0)::Cache c_m0;
        typename decltype(merge1)::Cache c_m1;
        typename decltype(merge2)::Cache c_m2;
        typename decltype(norm)::Cache c_norm;
        typename decltype(token)::Cache c_token;
        typename decltype(up0)::Cache c_up0;
        typename decltype(up1)::Cache c_up1;
        typename decltype(up2)::Cache c_up2;
        typename decltype(cat1)::Cache c_cat1;
        typename decltype(cat2)::Cache c_cat2;
        typename decltype(cat3)::Cache c_cat3;
        typename decltype(dstage1)::Cache c_d1;
        typename decltype(dstage2)::Cache c_d2;
        typename decltype(dstage3)::Cache c_d3;
        typename decltype(norm_up)::Cache c_norm_up;
        typename decltype(final_expand)::Cache c_final;
        typename decltype(output)::Cache c_output;
        typename decltype(up_linear)::Cache c_up_linear;
        typename decltype(sigmoid)::Cache c_sigmoid;
        // activations (names follow the forward pass in the header comment of SwinNet::forward)
        Tensor<S0, T> s0, c3, d3, n0, u2, de0, ds0, dc3, dd3, dn0, du2, dskip1;
        Tensor<S1, T> s1, c2, d2, u1, dm0, ds1, dc2, dd2, du1, dskip2;
        Tensor<S2, T> s2, c1, d1, u0, dm1, ds2, dc1, dd1, du0, dskip3;
        Tensor<S3, T> m2, s3, t, dm2, ds3, db, dt;
        Tensor<Full, T> f, df;
        Tensor<InShape, T> o, l, dl, dout, dimage, draw;
        Tensor<Shape<height, width, 6>, T> j, dj;
    };

    SwinNet() { set_drop_path_rate(0.1f); }

    // timm's stochastic depth: rates linspace(0, rate, sum(depths)); a decoder stage reuses the
    // encoder stage of the same width (SPEC §1.1).
    void set_drop_path_rate(float rate)
    {
        constexpr std::size_t total = depths[0] + depths[1] + depths[2] + depths[3];
        std::array<float, total> dpr{};
        for (std::size_t i = 0; i < total; ++i) dpr[i] = total > 1 ? rate * float(i) / float(total - 1) : 0.f;
        const float* r0 = dpr.data();
        const float* r1 = r0 + depths[0];
        const float* r2 = r1 + depths[1];
        const float* r3 = r2 + depths[2];
        set_stage_drop_path(stage0, r0, std::make_index_sequence<depths[0]>{});
        set_stage_drop_path(stage1, r1, std::make_index_sequence<depths[1]>{});
        set_stage_drop_path(stage2, r2, std::make_index_sequence<depths[2]>{});
        set_stage_drop_path(stage3, r3, std::make_index_sequence<depths[3]>{});
        set_stage_drop_path(dstage1, r2, std::make_index_sequence<depths[2]>{});
        set_stage_drop_path(dstage2, r1, std::make_index_sequence<depths[1]>{});
        set_stage_drop_path(dstage3, r0, std::make_index_sequence<depths[0]>{});
    }

    void init(Rng& rng)
    {
        std::uint64_t k = 0;
        visit_layers([&](auto& layer) {
            Rng r = rng.split(k++);
            init_layer(layer, r);
        });
        // timm's _init_weights covers every nn.Linear of the thesis model, the head's up_linear too.
        Rng r = rng.split(k);
        fill_truncated_normal(up_linear.weight.value, r, T(0), T(0.02), T(-2), T(2));
        up_linear.bias.value.zero();
    }

    void encode(const Tensor<in_shape, T>& image, Latent& z, Cache& c, Context& ctx) const
    {
        patch_embed.forward(image, z.skip1, c.c_embed, ctx);
        stage0.forward(z.skip1, c.s0, c.c_s0, ctx);
        merge0.forward(c.s0, z.skip2, c.c_m0, ctx);
        stage1.forward(z.skip2, c.s1, c.c_s1, ctx);
        merge1.forward(c.s1, z.skip3, c.c_m1, ctx);
        stage2.forward(z.skip3, c.s2, c.c_s2, ctx);
        merge2.forward(c.s2, c.m2, c.c_m2, ctx);
        stage3.forward(c.m2, c.s3, c.c_s3, ctx);
        norm.forward(c.s3, z.bottleneck, c.c_norm, ctx);
        if constexpr (Skips) z.image = image;
    }

    // t = token(b); u0 = up0(t); per decoder stage k: c = cat(u, skip) (U-Net), d = stage(c), u = upsample(d);
    // n0 = norm_up(d3); f = final_expand(n0); o = output(f); U-Net: l = up_linear([o, image]); y = sigmoid(l or o).
    void decode(const Latent& z, T direction, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        token.forward(z.bottleneck, direction, c.t, c.c_token, ctx);
        up0.forward(c.t, c.u0, c.c_up0, ctx);
        const Tensor<S2, T>* in1 = &c.u0;
        if constexpr (Skips) {
            cat1.forward(c.u0, z.skip3, c.c1, c.c_cat1, ctx);
            in1 = &c.c1;
        }
        dstage1.forward(*in1, c.d1, c.c_d1, ctx);
        up1.forward(c.d1, c.u1, c.c_up1, ctx);
        const Tensor<S1, T>* in2 = &c.u1;
        if constexpr (Skips) {
            cat2.forward(c.u1, z.skip2, c.c2, c.c_cat2, ctx);
            in2 = &c.c2;
        }
        dstage2.forward(*in2, c.d2, c.c_d2, ctx);
        up2.forward(c.d2, c.u2, c.c_up2, ctx);
        const Tensor<S0, T>* in3 = &c.u2;
        if constexpr (Skips) {
            cat3.forward(c.u2, z.skip1, c.c3, c.c_cat3, ctx);
            in3 = &c.c3;
        }
        dstage3.forward(*in3, c.d3, c.c_d3, ctx);
        norm_up.forward(c.d3, c.n0, c.c_norm_up, ctx);
        final_expand.forward(c.n0, c.f, c.c_final, ctx);
        output.forward(c.f, c.o, c.c_output, ctx);
        if constexpr (Skips) {
            raw_skip.forward(c.o, z.image, c.j, ctx);
            up_linear.forward(c.j, c.l, c.c_up_linear, ctx);
            sigmoid.forward(c.l, y, c.c_sigmoid, ctx);
        } else {
            sigmoid.forward(c.o, y, c.c_sigmoid, ctx);
        }
    }

    void forward(const Tensor<in_shape, T>& image, T direction, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        encode(image, c.latent, c, ctx);
        decode(c.latent, direction, y, c, ctx);
    }

    // Accumulates every parameter gradient of the last forward(image, direction) on this cache.
    void backward(const Tensor<in_shape, T>& image, T, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Cache& c, Context& ctx)
    {
        Latent& z = c.latent;
        if constexpr (Skips) {
            sigmoid.backward(c.l, y, dy, c.dl, c.c_sigmoid, ctx);
            up_linear.backward(c.j, c.l, c.dl, c.dj, c.c_up_linear, ctx);
            raw_skip.backward(c.dj, c.dout, c.draw, ctx);
        } else {
            sigmoid.backward(c.o, y, dy, c.dout, c.c_sigmoid, ctx);
        }
        output.backward(c.f, c.o, c.dout, c.df, c.c_output, ctx);
        final_expand.backward(c.n0, c.f, c.df, c.dn0, c.c_final, ctx);
        norm_up.backward(c.d3, c.n0, c.dn0, c.dd3, c.c_norm_up, ctx);
        if constexpr (Skips) {
            dstage3.backward(c.c3, c.d3, c.dd3, c.dc3, c.c_d3, ctx);
            cat3.backward(c.c3, c.dc3, c.du2, c.dskip1, c.c_cat3, ctx);
        } else {
            dstage3.backward(c.u2, c.d3, c.dd3, c.du2, c.c_d3, ctx);
        }
        up2.backward(c.d2, c.u2, c.du2, c.dd2, c.c_up2, ctx);
        if constexpr (Skips) {
            dstage2.backward(c.c2, c.d2, c.dd2, c.dc2, c.c_d2, ctx);
            cat2.backward(c.c2, c.dc2, c.du1, c.dskip2, c.c_cat2, ctx);
        } else {
            dstage2.backward(c.u1, c.d2, c.dd2, c.du1, c.c_d2, ctx);
        }
        up1.backward(c.d1, c.u1, c.du1, c.dd1, c.c_up1, ctx);
        if constexpr (Skips) {
            dstage1.backward(c.c1, c.d1, c.dd1, c.dc1, c.c_d1, ctx);
            cat1.backward(c.c1, c.dc1, c.du0, c.dskip3, c.c_cat1, ctx);
        } else {
            dstage1.backward(c.u0, c.d1, c.dd1, c.du0, c.c_d1, ctx);
        }
        up0.backward(c.t, c.u0, c.du0, c.dt, c.c_up0, ctx);
        token.backward(z.bottleneck, c.t, c.dt, c.db, c.c_token, ctx);
        // Encoder, adding the skips' gradients where their tensors were used.
        norm.backward(c.s3, z.bottleneck, c.db, c.ds3, c.c_norm, ctx);
        stage3.backward(c.m2, c.s3, c.ds3, c.dm2, c.c_s3, ctx);
        merge2.backward(c.s2, c.m2, c.dm2, c.ds2, c.c_m2, ctx);
        stage2.backward(z.skip3, c.s2, c.ds2, c.dm1, c.c_s2, ctx);
        if constexpr (Skips) kernels::add(c.dm1.data(), c.dskip3.data(), c.dm1.data(), c.dm1.size());
        merge1.backward(c.s1, z.skip3, c.dm1, c.ds1, c.c_m1, ctx);
        stage1.backward(z.skip2, c.s1, c.ds1, c.dm0, c.c_s1, ctx);
        if constexpr (Skips) kernels::add(c.dm0.data(), c.dskip2.data(), c.dm0.data(), c.dm0.size());
        merge0.backward(c.s0, z.skip2, c.dm0, c.ds0, c.c_m0, ctx);
        stage0.backward(z.skip1, c.s0, c.ds0, c.de0, c.c_s0, ctx);
        if constexpr (Skips) kernels::add(c.de0.data(), c.dskip1.data(), c.de0.data(), c.de0.size());
        patch_embed.backward(image, z.skip1, c.de0, c.dimage, c.c_embed, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        patch_embed.visit_parameters(prefixed("patch_embed", f));
        stage0.visit_parameters(prefixed("layers.0.blocks", f));
        merge0.visit_parameters(prefixed("layers.0.downsample", f));
        stage1.visit_parameters(prefixed("layers.1.blocks", f));
        merge1.visit_parameters(prefixed("layers.1.downsample", f));
        stage2.visit_parameters(prefixed("layers.2.blocks", f));
        merge2.visit_parameters(prefixed("layers.2.downsample", f));
        stage3.visit_parameters(prefixed("layers.3.blocks", f));
        norm.visit_parameters(prefixed("norm", f));
        token.visit_parameters(prefixed("image_identity_merge", f));
        up0.visit_parameters(prefixed("layers_up.0", f));
        if constexpr (Skips) cat1.visit_parameters(prefixed("concat_back_dim.1", f));
        dstage1.visit_parameters(prefixed("layers_up.1.blocks", f));
        up1.visit_parameters(prefixed("layers_up.1.upsample", f));
        if constexpr (Skips) cat2.visit_parameters(prefixed("concat_back_dim.2", f));
        dstage2.visit_parameters(prefixed("layers_up.2.blocks", f));
        up2.visit_parameters(prefixed("layers_up.2.upsample", f));
        if constexpr (Skips) cat3.visit_parameters(prefixed("concat_back_dim.3", f));
        dstage3.visit_parameters(prefixed("layers_up.3.blocks", f));
        norm_up.visit_parameters(prefixed("norm_up", f));
        final_expand.visit_parameters(prefixed("up", f));
        output.visit_parameters(prefixed("output", f));
        if constexpr (Skips) up_linear.visit_parameters(prefixed("up_linear", f));
    }

private:
    // Every learnable sub-layer, in a fixed order (initialisation streams depend on it).
    template <class F>
    void visit_layers(F&& f)
    {
        f(patch_embed), f(stage0), f(merge0), f(stage1), f(merge1), f(stage2), f(merge2), f(stage3), f(norm);
        f(token), f(up0), f(cat1), f(dstage1), f(up1), f(cat2), f(dstage2), f(up2), f(cat3), f(dstage3);
        f(norm_up), f(final_expand), f(output), f(up_linear);
    }
};

}  // namespace detail
}  // namespace parallax
