// parallax/layers/conv2d.hpp: 2-D convolution with zero padding on channels-last images (torch.nn.Conv2d).
//
// Input Shape<H, W, C>, output Shape<Ho, Wo, OutChannels> with Ho = (H + 2P - K) / S + 1. The kernel is
// stored OHWI (Out, K, K, C), so one output pixel is a dot product over K*K*C contiguous values: the
// layer copies those rows out (im2col) a block at a time and runs one GEMM per block with N = Out and
// K = K*K*C, the shape GEMMs like. 1x1 stride-1 convs are a GEMM on the input itself.
//   using Conv = parallax::Conv2d<56, 3, 1, 1>;                  // 3x3, stride 1, padding 1
//   Conv::bind<parallax::Shape<64, 64, 3>> conv;                 // (64, 64, 3) -> (64, 64, 56)
#pragma once

#include "parallax/core/gemm.hpp"
#include "parallax/layers/concepts.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace parallax {

namespace detail {

// Runtime extents, so the loops below are instantiated once per scalar type, not once per shape.
struct Conv2dGeometry {
    std::size_t h, w, c;          // input
    std::size_t ho, wo, out;      // output
    std::size_t k, stride, pad;

    constexpr std::size_t col_width() const noexcept { return k * k * c; }
    // The kernel columns kw in [lo, hi) of output column ow that land inside the input row.
    void kw_range(std::size_t ow, std::size_t& lo, std::size_t& hi) const noexcept
    {
        const auto w0 = std::ptrdiff_t(ow * stride) - std::ptrdiff_t(pad);
        lo = std::size_t(std::clamp<std::ptrdiff_t>(-w0, 0, std::ptrdiff_t(k)));
        hi = std::size_t(std::clamp<std::ptrdiff_t>(std::ptrdiff_t(w) - w0, std::ptrdiff_t(lo), std::ptrdiff_t(k)));
    }
};

// Rows [p0, p1) of the im2col matrix (one row per output pixel b*Ho*Wo + oh*Wo + ow, laid out
// (kh, kw, c) like the kernel), written to col starting at row p0 - first.
template <class T>
void conv2d_im2col(const Conv2dGeometry& g, const T* x, std::size_t first, std::size_t p0, std::size_t p1, T* col)
{
    const std::size_t width = g.col_width(), kc = g.k * g.c, plane = g.ho * g.wo;
    for (std::size_t p = p0; p < p1; ++p) {
        const std::size_t b = p / plane, oh = (p % plane) / g.wo, ow = p % g.wo;
        const T* xs = x + b * g.h * g.w * g.c;
        T* dst = col + (p - first) * width;
        std::size_t lo, hi;
        g.kw_range(ow, lo, hi);
        const auto w0 = std::ptrdiff_t(ow * g.stride) - std::ptrdiff_t(g.pad);
        for (std::size_t kh = 0; kh < g.k; ++kh, dst += kc) {
            const auto ih = std::ptrdiff_t(oh * g.stride + kh) - std::ptrdiff_t(g.pad);
            if (ih < 0 || ih >= std::ptrdiff_t(g.h) || lo == hi) {
                std::fill_n(dst, kc, T(0));
                continue;
            }
            // (kw, c) for kw in [lo, hi) is one contiguous run of the input row: a copy, not a gather.
            std::fill_n(dst, lo * g.c, T(0));
            std::copy_n(xs + (std::size_t(ih) * g.w + std::size_t(w0 + std::ptrdiff_t(lo))) * g.c, (hi - lo) * g.c,
                        dst + lo * g.c);
            std::fill_n(dst + hi * g.c, (g.k - hi) * g.c, T(0));
        }
    }
}

// dx += col2im(dcol) for the output image rows [r0, r1) (row r = b*Ho + oh) that dcol holds. It is
// written as a gather over input rows, so each thread owns the dx rows it writes: no atomics, and
// the sum order depends on nothing but the geometry.
template <class T>
void conv2d_col2im_add(const Conv2dGeometry& g, const T* dcol, std::size_t r0, std::size_t r1, T* dx, ThreadPool* pool)
{
    const std::size_t width = g.col_width(), kc = g.k * g.c;
    auto input_row = [&](std::size_t r, std::size_t kh) {  // linear input row of (output row r, kernel row kh), may be off the image
        return std::ptrdiff_t((r / g.ho) * g.h) + std::ptrdiff_t((r % g.ho) * g.stride + kh) - std::ptrdiff_t(g.pad);
    };
    const auto clip = [&](std::size_t r, std::ptrdiff_t i) {
        const auto base = std::ptrdiff_t((r / g.ho) * g.h);
        return std::clamp(i, base, base + std::ptrdiff_t(g.h));
    };
    const auto i0 = std::size_t(clip(r0, input_row(r0, 0)));
    const auto i1 = std::size_t(clip(r1 - 1, input_row(r1 - 1, g.k)));
    if (i1 <= i0) return;
    parallel_for(pool, i1 - i0, [&](std::size_t a, std::size_t e) {
        for (std::size_t i = i0 + a; i < i0 + e; ++i) {
            const std::size_t b = i / g.h, ih = i % g.h;
            T* drow = dx + i * g.w * g.c;
            for (std::size_t kh = 0; kh < g.k; ++kh) {
                const auto t = std::ptrdiff_t(ih + g.pad) - std::ptrdiff_t(kh);
                if (t < 0 || std::size_t(t) % g.stride != 0) continue;
                const std::size_t oh = std::size_t(t) / g.stride;
                const std::size_t r = b * g.ho + oh;
                if (oh >= g.ho || r < r0 || r >= r1) continue;
                const T* src = dcol + (r - r0) * g.wo * width + kh * kc;
                for (std::size_t ow = 0; ow < g.wo; ++ow, src += width) {
                    std::size_t lo, hi;
                    g.kw_range(ow, lo, hi);
                    const std::size_t n = (hi - lo) * g.c;
                    const T* s = src + lo * g.c;
                    T* d = drow + (ow * g.stride + lo - g.pad) * g.c;
                    for (std::size_t j = 0; j < n; ++j) d[j] += s[j];
                }
            }
        }
    });
}

// Output image rows per im2col block: about `budget` elements of scratch per thread, at least one row.
constexpr std::size_t conv2d_block_rows(const Conv2dGeometry& g, std::size_t total_rows, std::size_t threads)
{
    constexpr std::size_t budget = std::size_t{1} << 19;  // 2 MiB of floats: the block stays in L2/L3 between im2col and GEMM
    const std::size_t per_row = g.wo * g.col_width();
    return std::clamp<std::size_t>(budget * threads / per_row, 1, total_rows);
}

// y = conv(x, w) + bias (bias may be null) over `batch` images.
template <class T>
void conv2d_forward(const Conv2dGeometry& g, std::size_t batch, const T* x, const T* w, const T* bias, T* y,
                    std::vector<T>& col, ThreadPool* pool)
{
    const std::size_t width = g.col_width(), rows = batch * g.ho;
    if (rows == 0) return;
    const bool direct = g.k == 1 && g.stride == 1 && g.pad == 0;
    const std::size_t block = direct ? rows : conv2d_block_rows(g, rows, pool ? pool->size() : 1);
    if (!direct) col.resize(std::max(col.size(), block * g.wo * width));
    for (std::size_t r0 = 0; r0 < rows; r0 += block) {
        const std::size_t r1 = std::min(rows, r0 + block), p0 = r0 * g.wo, m = (r1 - r0) * g.wo;
        const T* a = x + p0 * width;  // direct: the input rows are the im2col rows
        if (!direct) {
            parallel_for(pool, m, [&](std::size_t s, std::size_t e) { conv2d_im2col(g, x, p0, p0 + s, p0 + e, col.data()); });
            a = col.data();
        }
        T* yb = y + p0 * g.out;
        if (bias)
            for (std::size_t p = 0; p < m; ++p) std::copy_n(bias, g.out, yb + p * g.out);
        gemm(Trans::no, Trans::yes, m, g.out, width, T(1), a, width, w, width, bias ? T(1) : T(0), yb, g.out, pool);
    }
}

// dx = d loss / dx; dw += d loss / dw; dbias += d loss / dbias (dbias may be null).
template <class T>
void conv2d_backward(const Conv2dGeometry& g, std::size_t batch, const T* x, const T* w, const T* dy, T* dx, T* dw,
                     T* dbias, std::vector<T>& col, std::vector<double>& acc, ThreadPool* pool)
{
    const std::size_t width = g.col_width(), rows = batch * g.ho, pixels = rows * g.wo;
    if (dbias) {
        // Summed in double: a float running sum over batch*Ho*Wo pixels would lose the small terms.
        acc.assign(g.out, 0.0);
        for (std::size_t p = 0; p < pixels; ++p)
            for (std::size_t o = 0; o < g.out; ++o) acc[o] += double(dy[p * g.out + o]);
        for (std::size_t o = 0; o < g.out; ++o) dbias[o] += T(acc[o]);
    }
    if (pixels == 0) return;
    if (g.k == 1 && g.stride == 1 && g.pad == 0) {
        gemm(Trans::yes, Trans::no, g.out, width, pixels, T(1), dy, g.out, x, width, T(1), dw, width, pool);
        gemm(Trans::no, Trans::no, pixels, width, g.out, T(1), dy, g.out, w, width, T(0), dx, width, pool);
        return;
    }
    std::fill_n(dx, batch * g.h * g.w * g.c, T(0));
    const std::size_t block = conv2d_block_rows(g, rows, pool ? pool->size() : 1);
    col.resize(std::max(col.size(), block * g.wo * width));
    for (std::size_t r0 = 0; r0 < rows; r0 += block) {
        const std::size_t r1 = std::min(rows, r0 + block), p0 = r0 * g.wo, m = (r1 - r0) * g.wo;
        const T* dyb = dy + p0 * g.out;
        parallel_for(pool, m, [&](std::size_t s, std::size_t e) { conv2d_im2col(g, x, p0, p0 + s, p0 + e, col.data()); });
        gemm(Trans::yes, Trans::no, g.out, width, m, T(1), dyb, g.out, col.data(), width, T(1), dw, width, pool);
        // The block's im2col rows are spent: the same scratch takes d loss / d col.
        gemm(Trans::no, Trans::no, m, width, g.out, T(1), dyb, g.out, w, width, T(0), col.data(), width, pool);
        conv2d_col2im_add(g, col.data(), r0, r1, dx, pool);
    }
}

// The kernel must fit the padded input; the numbers show up in the instantiation this sits in.
template <std::size_t H, std::size_t W, std::size_t Kernel, std::size_t Padding>
constexpr bool conv2d_kernel_fits()
{
    static_assert(Kernel <= H + 2 * Padding && Kernel <= W + 2 * Padding,
                  "parallax::Conv2d: the kernel does not fit the padded input (Kernel > H + 2*Padding or W + 2*Padding; "
                  "H, W, Kernel, Padding are shown above): use a smaller kernel or more padding");
    return true;
}

}  // namespace detail

template <ShapeType InShape, std::size_t OutChannels, std::size_t Kernel, std::size_t Stride = 1, std::size_t Padding = 0,
          bool HasBias = true, class T = float>
struct Conv2dLayer {
    static_assert(InShape::rank == 3, "parallax::Conv2d: the input must be an image Shape<H, W, C> (channels last)");
    static_assert(OutChannels > 0 && Kernel > 0 && Stride > 0,
                  "parallax::Conv2d: OutChannels, Kernel and Stride must be > 0");
    static_assert(detail::conv2d_kernel_fits<InShape::dim(0), InShape::dim(1), Kernel, Padding>());

    using in_shape = InShape;
    using value_type = T;
    static constexpr std::size_t height = InShape::dim(0);
    static constexpr std::size_t width = InShape::dim(1);
    static constexpr std::size_t in_channels = InShape::dim(2);
    static constexpr std::size_t out_channels = OutChannels;
    static constexpr std::size_t kernel = Kernel;
    static constexpr std::size_t stride = Stride;
    static constexpr std::size_t padding = Padding;
    static constexpr bool has_bias = HasBias;
    static constexpr std::size_t out_height = (height + 2 * Padding - Kernel) / Stride + 1;
    static constexpr std::size_t out_width = (width + 2 * Padding - Kernel) / Stride + 1;
    static constexpr std::size_t fan_in = in_channels * Kernel * Kernel;
    using out_shape = Shape<out_height, out_width, OutChannels>;
    static constexpr std::uint32_t version = 1;

    Param<Shape<OutChannels, Kernel, Kernel, in_channels>, T> weight;  // (Out, K, K, In): OHWI
    Param<Shape<OutChannels>, T> bias;                                 // (Out); unused and not visited without bias
    struct Cache {
        std::vector<T> col;         // (block pixels, K*K*In) im2col scratch; grows once, then reused
        std::vector<double> db;     // (Out) bias-gradient accumulator
    };

    static constexpr detail::Conv2dGeometry geometry{height, width, in_channels, out_height, out_width,
                                                     OutChannels,  Kernel, Stride,      Padding};

    // PyTorch's reset_parameters: kaiming_uniform(a = sqrt(5)) = U(+-1/sqrt(fan_in)) for W and b.
    void init(Rng& rng)
    {
        const T bound = T(1) / std::sqrt(T(fan_in));
        fill_uniform(weight.value, rng, -bound, bound);
        if constexpr (HasBias) fill_uniform(bias.value, rng, -bound, bound);
    }

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& cache, Context& ctx) const
    {
        y.resize(x.batch());
        detail::conv2d_forward(geometry, x.batch(), x.data(), weight.data(), HasBias ? bias.data() : nullptr, y.data(),
                               cache.col, ctx.pool);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& cache, Context& ctx)
    {
        PARALLAX_ASSERT(dy.batch() == x.batch(), "parallax::Conv2d: dy must hold as many samples as x");
        dx.resize(x.batch());
        detail::conv2d_backward(geometry, x.batch(), x.data(), weight.data(), dy.data(), dx.data(), weight.grad.data(),
                                HasBias ? bias.grad.data() : nullptr, cache.col, cache.db, ctx.pool);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        f(std::string_view("weight"), weight);
        if constexpr (HasBias) f(std::string_view("bias"), bias);
    }
};

template <std::size_t OutChannels, std::size_t Kernel, std::size_t Stride = 1, std::size_t Padding = 0, bool HasBias = true>
struct Conv2d {
    template <ShapeType InShape, class T = float>
    using bind = Conv2dLayer<InShape, OutChannels, Kernel, Stride, Padding, HasBias, T>;
};

}  // namespace parallax
