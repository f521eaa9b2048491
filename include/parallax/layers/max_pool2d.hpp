// parallax/layers/max_pool2d.hpp: max pooling over K x K windows of a channels-last image (torch.nn.MaxPool2d).
//
// Input Shape<H, W, C>, output Shape<(H - K) / S + 1, (W - K) / S + 1, C> (no padding, floor mode,
// PyTorch's defaults). The window's argmax is kept in the cache for backward. Ties go to the first
// maximum in (kh, kw) scan order and a NaN wins, as in PyTorch's CPU kernel (`val > max || isnan(val)`).
//   using Pool = parallax::MaxPool2d<2>;                        // 2x2, stride 2
//   Pool::bind<parallax::Shape<64, 64, 56>> pool;               // (64, 64, 56) -> (32, 32, 56)
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/layers/concepts.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace parallax {

namespace detail {

struct MaxPool2dGeometry {
    std::size_t h, w, c, ho, wo, k, stride;
};

// Output image rows [r0, r1) (row r = b*Ho + oh); argmax is the input offset within the sample.
template <class T>
void max_pool2d_forward_rows(const MaxPool2dGeometry& g, const T* x, T* y, std::uint32_t* argmax, std::size_t r0,
                             std::size_t r1)
{
    for (std::size_t r = r0; r < r1; ++r) {
        const std::size_t b = r / g.ho, oh = r % g.ho;
        const T* xs = x + b * g.h * g.w * g.c;
        for (std::size_t ow = 0; ow < g.wo; ++ow) {
            T* yo = y + (r * g.wo + ow) * g.c;
            std::uint32_t* ao = argmax + (r * g.wo + ow) * g.c;
            // Channels are the inner loop: each window element is one contiguous channel run.
            for (std::size_t kh = 0; kh < g.k; ++kh)
                for (std::size_t kw = 0; kw < g.k; ++kw) {
                    const std::size_t off = ((oh * g.stride + kh) * g.w + ow * g.stride + kw) * g.c;
                    if (kh == 0 && kw == 0) {
                        std::copy_n(xs + off, g.c, yo);
                        for (std::size_t c = 0; c < g.c; ++c) ao[c] = std::uint32_t(off + c);
                    } else {
                        kernels::argmax_step(xs + off, std::uint32_t(off), yo, ao, g.c);
                    }
                }
        }
    }
}

}  // namespace detail

template <ShapeType InShape, std::size_t Kernel, std::size_t Stride = Kernel, class T = float>
struct MaxPool2dLayer {
    static_assert(InShape::rank == 3, "parallax::MaxPool2d: the input must be an image Shape<H, W, C> (channels last)");
    static_assert(Kernel > 0 && Stride > 0, "parallax::MaxPool2d: Kernel and Stride must be > 0");
    static_assert(Kernel <= InShape::dim(0) && Kernel <= InShape::dim(1),
                  "parallax::MaxPool2d: the window is larger than the image (Kernel > H or W; there is no padding)");
    static_assert(InShape::size < (std::size_t{1} << 32), "parallax::MaxPool2d: a sample must have fewer than 2^32 elements");

    using in_shape = InShape;
    using value_type = T;
    static constexpr std::size_t kernel = Kernel;
    static constexpr std::size_t stride = Stride;
    static constexpr std::size_t out_height = (InShape::dim(0) - Kernel) / Stride + 1;
    static constexpr std::size_t out_width = (InShape::dim(1) - Kernel) / Stride + 1;
    using out_shape = Shape<out_height, out_width, InShape::dim(2)>;

    struct Cache {
        Tensor<out_shape, std::uint32_t> argmax;  // (Ho, Wo, C): offset of the max within the input sample
    };

    static constexpr detail::MaxPool2dGeometry geometry{InShape::dim(0), InShape::dim(1), InShape::dim(2), out_height,
                                                        out_width,       Kernel,          Stride};

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& cache, Context& ctx) const
    {
        y.resize(x.batch());
        cache.argmax.resize(x.batch());
        parallel_for(ctx.pool, x.batch() * out_height, [&](std::size_t r0, std::size_t r1) {
            detail::max_pool2d_forward_rows(geometry, x.data(), y.data(), cache.argmax.data(), r0, r1);
        });
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& cache, Context& ctx)
    {
        PARALLAX_ASSERT(cache.argmax.batch() == x.batch() && dy.batch() == x.batch(),
                        "parallax::MaxPool2d: backward needs the cache of a forward on the same batch");
        dx.resize(x.batch());
        // Overlapping windows (Stride < Kernel) can route two outputs to one input: a thread owns whole samples.
        parallel_for(ctx.pool, x.batch(), [&](std::size_t b0, std::size_t b1) {
            for (std::size_t b = b0; b < b1; ++b) {
                T* d = dx.sample(b);
                std::fill_n(d, in_shape::size, T(0));
                const T* g = dy.sample(b);
                const std::uint32_t* a = cache.argmax.sample(b);
                for (std::size_t i = 0; i < out_shape::size; ++i) d[a[i]] += g[i];
            }
        });
    }

    template <class F>
    void visit_parameters(F&&) {}
};

template <std::size_t Kernel, std::size_t Stride = Kernel>
struct MaxPool2d {
    template <ShapeType InShape, class T = float>
    using bind = MaxPool2dLayer<InShape, Kernel, Stride, T>;
};

}  // namespace parallax
