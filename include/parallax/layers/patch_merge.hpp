// parallax/layers/patch_merge.hpp: Swin's 2x2 patch merging, the encoder's downsampling (Liu et al. 2021, §3.1).
//
// Shape<H, W, C> -> Shape<H/2, W/2, Out> (Out = 2C by default): the four pixels of each 2x2 patch are
// concatenated in the order (even row, even col), (odd, even), (even, odd), (odd, odd) — timm's
// x0, x1, x2, x3 — then LayerNorm(4C) ("norm") and Linear(4C -> Out, no bias) ("reduction").
//   PatchMerge<>::bind<Shape<32, 32, 96>> merge;   // -> Shape<16, 16, 192>
#pragma once

#include "parallax/core/workspace.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/detail/patch_shuffle.hpp"
#include "parallax/layers/layer_norm.hpp"
#include "parallax/layers/linear.hpp"

namespace parallax {

template <ShapeType InShape, std::size_t OutChannels, class T = float>
struct PatchMergeLayer {
    static_assert(InShape::rank == 3, "parallax::PatchMerge: input must be a token map Shape<H, W, C>");
    static_assert(InShape::dim(0) % 2 == 0 && InShape::dim(1) % 2 == 0,
                  "parallax::PatchMerge: H and W must be even (2x2 patches are merged)");
    static constexpr std::size_t height = InShape::dim(0) / 2, width = InShape::dim(1) / 2, channels = InShape::dim(2);
    static constexpr std::size_t out_channels = OutChannels == 0 ? 2 * channels : OutChannels;
    using in_shape = InShape;
    using merged_shape = Shape<height, width, 4 * channels>;
    using out_shape = Shape<height, width, out_channels>;
    using value_type = T;
    static constexpr std::uint32_t version = 1;

    LayerNormLayer<merged_shape, T> norm;                        // (4C)
    LinearLayer<merged_shape, out_channels, false, T> reduction;  // (Out, 4C)

    struct Cache {
        Tensor<merged_shape, T> merged, normed;
        typename LayerNormLayer<merged_shape, T>::Cache norm;
        typename LinearLayer<merged_shape, out_channels, false, T>::Cache reduction;
    };

    void init(Rng& rng)
    {
        norm.init(rng);
        fill_truncated_normal(reduction.weight.value, rng, T(0), T(0.02), T(-2), T(2));
    }

    // Merged pixel (i, j), slot q in [x0, x1, x2, x3] comes from input pixel (2i + q % 2, 2j + q / 2).
    static void gather(const T* x, T* m) noexcept { detail::patch_shuffle(x, m, height, width, 2, channels, true, true); }
    static void scatter(const T* m, T* x) noexcept { detail::patch_shuffle(m, x, height, width, 2, channels, true, false); }

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        c.merged.resize(x.batch());
        parallel_for(ctx.pool, x.batch(), [&](std::size_t b0, std::size_t b1) {
            for (std::size_t b = b0; b < b1; ++b) gather(x.sample(b), c.merged.sample(b));
        });
        norm.forward(c.merged, c.normed, c.norm, ctx);
        reduction.forward(c.normed, y, c.reduction, ctx);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& c, Context& ctx)
    {
        Workspace::Frame frame;  // this call's gradients
        auto dnormed = frame.take<merged_shape, T>(x.batch()), dmerged = frame.take<merged_shape, T>(x.batch());
        reduction.backward(c.normed, y, dy, dnormed, c.reduction, ctx);
        norm.backward(c.merged, c.normed, dnormed, dmerged, c.norm, ctx);
        dx.resize(x.batch());
        parallel_for(ctx.pool, x.batch(), [&](std::size_t b0, std::size_t b1) {
            for (std::size_t b = b0; b < b1; ++b) scatter(dmerged.sample(b), dx.sample(b));
        });
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        norm.visit_parameters(prefixed("norm", f));
        reduction.visit_parameters(prefixed("reduction", f));
    }
};

// OutChannels = 0 means 2C, Swin's choice.
template <std::size_t OutChannels = 0>
struct PatchMerge {
    template <ShapeType InShape, class T = float>
    using bind = PatchMergeLayer<InShape, OutChannels, T>;
};

}  // namespace parallax
