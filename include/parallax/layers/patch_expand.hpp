// parallax/layers/patch_expand.hpp: Swin-Unet's patch expanding, the decoder's upsampling (Cao et al. 2021, §3.4).
//
// Shape<H, W, C> -> Shape<H*S, W*S, Out>: Linear(C -> S*S*Out, no bias) ("expand"), then the einops
// rearrange 'b h w (p1 p2 c) -> b (h p1) (w p2) c' (channel k goes to p1 = k / (S*Out),
// p2 = (k / Out) % S, c = k % Out, output pixel (h*S + p1, w*S + p2)), then LayerNorm(Out) ("norm").
// PatchExpand is S = 2, Out = C/2; FinalExpand<P> is S = P (the patch size), Out = C (SPEC §1.1).
//   PatchExpand::bind<Shape<4, 4, 768>> up;        // -> Shape<8, 8, 384>
//   FinalExpand<2>::bind<Shape<32, 32, 96>> last;  // -> Shape<64, 64, 96>
#pragma once

#include "parallax/core/workspace.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/detail/patch_shuffle.hpp"
#include "parallax/layers/layer_norm.hpp"
#include "parallax/layers/linear.hpp"

namespace parallax {

template <ShapeType InShape, std::size_t Scale, std::size_t OutChannels, class T = float>
struct PatchExpandLayer {
    static_assert(InShape::rank == 3, "parallax::PatchExpand: input must be a token map Shape<H, W, C>");
    static_assert(Scale >= 1 && OutChannels >= 1, "parallax::PatchExpand: scale and output channels must be positive");
    static constexpr std::size_t height = InShape::dim(0), width = InShape::dim(1), channels = InShape::dim(2);
    static constexpr std::size_t scale = Scale, out_channels = OutChannels;
    using in_shape = InShape;
    using expanded_shape = Shape<height, width, Scale * Scale * OutChannels>;
    using out_shape = Shape<height * Scale, width * Scale, OutChannels>;
    using value_type = T;
    static constexpr std::uint32_t version = 1;

    LinearLayer<InShape, Scale * Scale * OutChannels, false, T> expand;  // (S*S*Out, C)
    LayerNormLayer<out_shape, T> norm;                                   // (Out)

    struct Cache {
        Tensor<expanded_shape, T> expanded;
        Tensor<out_shape, T> arranged;
        typename LinearLayer<InShape, Scale * Scale * OutChannels, false, T>::Cache expand;
        typename LayerNormLayer<out_shape, T>::Cache norm;
    };

    void init(Rng& rng)
    {
        fill_truncated_normal(expand.weight.value, rng, T(0), T(0.02), T(-2), T(2));
        norm.init(rng);
    }

    // (h, w, p1, p2, c) of the expanded map <-> (h*S + p1, w*S + p2, c) of the output: contiguous runs of Out channels.
    template <bool ToOutput>
    static void rearrange(const T* from, T* to) noexcept
    {
        detail::patch_shuffle(from, to, height, width, Scale, OutChannels, false, !ToOutput);
    }

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        expand.forward(x, c.expanded, c.expand, ctx);
        c.arranged.resize(x.batch());
        parallel_for(ctx.pool, x.batch(), [&](std::size_t b0, std::size_t b1) {
            for (std::size_t b = b0; b < b1; ++b) rearrange<true>(c.expanded.sample(b), c.arranged.sample(b));
        });
        norm.forward(c.arranged, y, c.norm, ctx);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& c, Context& ctx)
    {
        Workspace::Frame frame;  // this call's gradients
        auto darranged = frame.take<out_shape, T>(x.batch());
        auto dexpanded = frame.take<expanded_shape, T>(x.batch());
        norm.backward(c.arranged, y, dy, darranged, c.norm, ctx);
        parallel_for(ctx.pool, x.batch(), [&](std::size_t b0, std::size_t b1) {
            for (std::size_t b = b0; b < b1; ++b) rearrange<false>(darranged.sample(b), dexpanded.sample(b));
        });
        expand.backward(x, c.expanded, dexpanded, dx, c.expand, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        expand.visit_parameters(prefixed("expand", f));
        norm.visit_parameters(prefixed("norm", f));
    }
};

// x2 up, half the channels (Swin-Unet's PatchExpand).
struct PatchExpand {
    template <ShapeType InShape, class T = float>
    using bind = PatchExpandLayer<InShape, 2, InShape::last() / 2, T>;
};

// x Patch up, same channels (Swin-Unet's FinalPatchExpand_X4 with dim_scale = patch size).
template <std::size_t Patch>
struct FinalExpand {
    template <ShapeType InShape, class T = float>
    using bind = PatchExpandLayer<InShape, Patch, InShape::last(), T>;
};

}  // namespace parallax
