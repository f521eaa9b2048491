// parallax/layers/patch_embed.hpp: Swin's patch embedding: a P x P convolution with stride P, then LayerNorm.
//
// Shape<H, W, 3> -> Shape<H/P, W/P, Embed> token map (timm PatchEmbed with patch_norm: "proj" is the
// conv with bias, "norm" the LayerNorm(Embed)). No padding: H and W must be multiples of P (SPEC §1.1).
// The conv keeps PyTorch's default initialisation (kaiming_uniform), as in the thesis code.
//   PatchEmbed<96, 2>::bind<Shape<64, 64, 3>> embed;   // -> Shape<32, 32, 96>
#pragma once

#include "parallax/core/workspace.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/conv2d.hpp"
#include "parallax/layers/layer_norm.hpp"

namespace parallax {

template <ShapeType InShape, std::size_t Embed, std::size_t Patch, class T = float>
struct PatchEmbedLayer {
    static_assert(InShape::rank == 3, "parallax::PatchEmbed: input must be an image Shape<H, W, C>");
    static_assert(InShape::dim(0) % Patch == 0 && InShape::dim(1) % Patch == 0,
                  "parallax::PatchEmbed: H and W must be multiples of the patch size (there is no padding; pad or resize the images)");
    using in_shape = InShape;
    using out_shape = Shape<InShape::dim(0) / Patch, InShape::dim(1) / Patch, Embed>;
    using value_type = T;
    static constexpr std::size_t patch = Patch, embed = Embed;
    static constexpr std::uint32_t version = 1;

    Conv2dLayer<InShape, Embed, Patch, Patch, 0, true, T> proj;  // (Embed, P, P, C)
    LayerNormLayer<out_shape, T> norm;

    struct Cache {
        Tensor<out_shape, T> projected;
        typename Conv2dLayer<InShape, Embed, Patch, Patch, 0, true, T>::Cache proj;
        typename LayerNormLayer<out_shape, T>::Cache norm;
    };

    void init(Rng& rng)
    {
        proj.init(rng);
        norm.init(rng);
    }

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        proj.forward(x, c.projected, c.proj, ctx);
        norm.forward(c.projected, y, c.norm, ctx);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& c, Context& ctx)
    {
        Workspace::Frame frame;  // this call's gradient
        auto dprojected = frame.take<out_shape, T>(x.batch());
        norm.backward(c.projected, y, dy, dprojected, c.norm, ctx);
        proj.backward(x, c.projected, dprojected, dx, c.proj, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        proj.visit_parameters(prefixed("proj", f));
        norm.visit_parameters(prefixed("norm", f));
    }
};

template <std::size_t Embed, std::size_t Patch>
struct PatchEmbed {
    template <ShapeType InShape, class T = float>
    using bind = PatchEmbedLayer<InShape, Embed, Patch, T>;
};

}  // namespace parallax
