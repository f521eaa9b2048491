// parallax/layers/upsample.hpp: nearest-neighbour x2 upsampling of a channels-last image.
//
// Input Shape<H, W, C>, output Shape<2H, 2W, C> with y[2h + i, 2w + j] = x[h, w] for i, j in {0, 1}:
// torch.nn.Upsample(scale_factor=2) in its default 'nearest' mode, the up-sampling of the CNN
// U-Net's up_conv (SPEC §1.4). Backward sums each 2x2 block of dy.
//   using Up = parallax::Upsample2x;
//   Up::bind<parallax::Shape<8, 8, 896>> up;                     // (8, 8, 896) -> (16, 16, 896)
#pragma once

#include "parallax/layers/concepts.hpp"

#include <algorithm>
#include <cstddef>

namespace parallax {

template <ShapeType InShape, class T = float>
struct Upsample2xLayer {
    static_assert(InShape::rank == 3, "parallax::Upsample2x: the input must be an image Shape<H, W, C> (channels last)");
    using in_shape = InShape;
    using value_type = T;
    static constexpr std::size_t height = InShape::dim(0), width = InShape::dim(1), channels = InShape::dim(2);
    using out_shape = Shape<2 * height, 2 * width, channels>;
    struct Cache {};

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache&, Context& ctx) const
    {
        y.resize(x.batch());
        parallel_for(ctx.pool, x.batch() * height, [&](std::size_t r0, std::size_t r1) {
            for (std::size_t r = r0; r < r1; ++r) {  // r = b*H + h: input row r makes output rows 2r and 2r + 1
                const T* src = x.data() + r * width * channels;
                T* top = y.data() + 2 * r * (2 * width) * channels;
                for (std::size_t w = 0; w < width; ++w) {
                    std::copy_n(src + w * channels, channels, top + 2 * w * channels);
                    std::copy_n(src + w * channels, channels, top + (2 * w + 1) * channels);
                }
                std::copy_n(top, 2 * width * channels, top + 2 * width * channels);
            }
        });
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache&, Context& ctx)
    {
        PARALLAX_ASSERT(dy.batch() == x.batch(), "parallax::Upsample2x: dy must hold as many samples as x");
        dx.resize(x.batch());
        constexpr std::size_t out_row = 2 * width * channels;
        parallel_for(ctx.pool, x.batch() * height, [&](std::size_t r0, std::size_t r1) {
            for (std::size_t r = r0; r < r1; ++r) {
                T* d = dx.data() + r * width * channels;
                const T* top = dy.data() + 2 * r * out_row;
                const T* bottom = top + out_row;
                for (std::size_t w = 0; w < width; ++w)
                    for (std::size_t c = 0; c < channels; ++c) {
                        const std::size_t a = 2 * w * channels + c, b = a + channels;
                        d[w * channels + c] = (top[a] + top[b]) + (bottom[a] + bottom[b]);
                    }
            }
        });
    }

    template <class F>
    void visit_parameters(F&&) {}
};

struct Upsample2x {
    template <ShapeType InShape, class T = float>
    using bind = Upsample2xLayer<InShape, T>;
};

}  // namespace parallax
