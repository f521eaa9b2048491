// parallax/layers/conv2d.hpp: 2-D convolution with zero padding on channels-last images (torch.nn.Conv2d).
//
// Input Shape<H, W, C>, output Shape<Ho, Wo, OutChannels> with Ho = (H + 2P - K) / S + 1. The kernel is
// stored OHWI (Out, K, K, C), so one output pixel is a dot product over K rows of K*C contiguous
// values of the zero-padded input: the GEMM (N = Out, K = K*K*C) reads those runs in place (im2col
// without the copy; core/gemm.hpp's GatheredRows), a block of rows at a time. The weight gradient
// reads them the same way, and a stride-1 conv's input gradient is itself a stride-1 conv of dy.
// 1x1 stride-1 convs are a GEMM on the input itself.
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

// Scratch of one layer; each vector grows to its largest size, then is reused.
template <class T>
struct Conv2dScratch {
    std::vector<T> pad;                 // zero-padded input rows of one block
    std::vector<std::size_t> rows;      // per output pixel of the block: where its receptive field starts in `pad`
    std::vector<T> aux;                 // dW^T (few outputs), then the flipped kernel (stride-1 dx) or d loss / d col (strided dx)
    std::vector<double> db;             // (Out) bias-gradient accumulator
};

// Output image rows per block: about `budget` padded input values per thread, at least one row.
constexpr std::size_t conv2d_block_rows(const Conv2dGeometry& g, std::size_t total_rows, std::size_t threads)
{
    constexpr std::size_t budget = std::size_t{1} << 19;  // 2 MiB of floats: the block stays in L2/L3 while the GEMM reads it
    const std::size_t per_row = g.stride * (g.w + 2 * g.pad) * g.c;
    return std::clamp<std::size_t>(budget * threads / per_row, 1, total_rows);
}

// The im2col matrix of output rows [r0, r1) (row r = b*Ho + oh), without the copy: the input rows
// those outputs read are copied once, zero-padded, image by image (rows oh0*S - P ... (oh1-1)*S - P + K - 1
// of each), and the receptive field of output pixel (oh, ow) is then K runs of K*C values, one per
// kernel row, Wp*C apart. That matrix's rows are laid out (kh, kw, c) like the OHWI kernel.
template <class T>
GatheredRows<T> conv2d_gather(const Conv2dGeometry& g, const T* x, std::size_t r0, std::size_t r1, Conv2dScratch<T>& s,
                              ThreadPool* pool)
{
    const std::size_t line = (g.w + 2 * g.pad) * g.c, b0 = r0 / g.ho, b1 = (r1 - 1) / g.ho + 1;
    auto span = [&](std::size_t b, std::size_t& oh0, std::size_t& oh1) {  // output rows of image b in the block
        oh0 = std::max(r0, b * g.ho) - b * g.ho;
        oh1 = std::min(r1, (b + 1) * g.ho) - b * g.ho;
        return (oh1 - oh0 - 1) * g.stride + g.k;  // padded input lines they read
    };
    std::size_t lines = 0, oh0, oh1;
    for (std::size_t b = b0; b < b1; ++b) lines += span(b, oh0, oh1);
    s.pad.resize(std::max(s.pad.size(), lines * line));
    s.rows.resize(std::max(s.rows.size(), (r1 - r0) * g.wo));
    for (std::size_t b = b0, first = 0; b < b1; ++b) {
        const std::size_t n = span(b, oh0, oh1);
        const T* xs = x + b * g.h * g.w * g.c;
        T* base = s.pad.data() + first * line;
        parallel_for(pool, n, [&](std::size_t l0, std::size_t l1) {
            for (std::size_t l = l0; l < l1; ++l) {
                T* d = base + l * line;
                const auto ih = std::ptrdiff_t(oh0 * g.stride + l) - std::ptrdiff_t(g.pad);
                if (ih < 0 || ih >= std::ptrdiff_t(g.h)) {
                    std::fill_n(d, line, T(0));
                    continue;
                }
                std::fill_n(d, g.pad * g.c, T(0));
                std::copy_n(xs + std::size_t(ih) * g.w * g.c, g.w * g.c, d + g.pad * g.c);
                std::fill_n(d + (g.pad + g.w) * g.c, g.pad * g.c, T(0));
            }
        });
        std::size_t* off = s.rows.data() + (b * g.ho + oh0 - r0) * g.wo;
        for (std::size_t oh = oh0; oh < oh1; ++oh)
            for (std::size_t ow = 0; ow < g.wo; ++ow) *off++ = (first + (oh - oh0) * g.stride) * line + ow * g.stride * g.c;
        first += n;
    }
    return {s.pad.data(), s.rows.data(), g.k * g.c, line};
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

// y = conv(x, w) + bias (bias may be null) over `batch` images.
template <class T>
void conv2d_forward(const Conv2dGeometry& g, std::size_t batch, const T* x, const T* w, const T* bias, T* y,
                    Conv2dScratch<T>& s, ThreadPool* pool)
{
    const std::size_t width = g.col_width(), rows = batch * g.ho;
    if (rows == 0) return;
    const bool direct = g.k == 1 && g.stride == 1 && g.pad == 0;  // the input rows are the im2col rows
    const std::size_t block = direct ? rows : conv2d_block_rows(g, rows, pool ? pool->size() : 1);
    for (std::size_t r0 = 0; r0 < rows; r0 += block) {
        const std::size_t r1 = std::min(rows, r0 + block), p0 = r0 * g.wo, m = (r1 - r0) * g.wo;
        T* yb = y + p0 * g.out;
        if (bias)
            for (std::size_t p = 0; p < m; ++p) std::copy_n(bias, g.out, yb + p * g.out);
        const T beta = bias ? T(1) : T(0);
        if (direct) gemm(Trans::no, Trans::yes, m, g.out, width, T(1), x + p0 * width, width, w, width, beta, yb, g.out, pool);
        else gemm(Trans::no, conv2d_gather(g, x, r0, r1, s, pool), Trans::yes, m, g.out, width, T(1), w, width, beta, yb, g.out, pool);
    }
}

// dx = d loss / dx; dw += d loss / dw; dbias += d loss / dbias (dx and dbias may be null).
template <class T>
void conv2d_backward(const Conv2dGeometry& g, std::size_t batch, const T* x, const T* w, const T* dy, T* dx, T* dw,
                     T* dbias, Conv2dScratch<T>& s, ThreadPool* pool)
{
    const std::size_t width = g.col_width(), rows = batch * g.ho, pixels = rows * g.wo;
    if (dbias) {
        // Summed in double: a float running sum over batch*Ho*Wo pixels would lose the small terms.
        s.db.assign(g.out, 0.0);
        for (std::size_t p = 0; p < pixels; ++p)
            for (std::size_t o = 0; o < g.out; ++o) s.db[o] += double(dy[p * g.out + o]);
        for (std::size_t o = 0; o < g.out; ++o) dbias[o] += T(s.db[o]);
    }
    if (pixels == 0) return;
    if (g.k == 1 && g.stride == 1 && g.pad == 0) {
        gemm(Trans::yes, Trans::no, g.out, width, pixels, T(1), dy, g.out, x, width, T(1), dw, width, pool);
        if (dx) gemm(Trans::no, Trans::no, pixels, width, g.out, T(1), dy, g.out, w, width, T(0), dx, width, pool);
        return;
    }
    const std::size_t threads = pool ? pool->size() : 1, block = conv2d_block_rows(g, rows, threads);
    // Few output channels: dW^T = col^T dy, which packs only dy; dW = dy^T col would pack col (the
    // im2col copy again) to serve only Out / 6 row tiles. Added in transposed at the end.
    const bool transposed = g.out <= 32;
    if (transposed) s.aux.resize(std::max(s.aux.size(), width * g.out));
    for (std::size_t r0 = 0; r0 < rows; r0 += block) {
        const std::size_t r1 = std::min(rows, r0 + block), m = (r1 - r0) * g.wo;
        const T* dyb = dy + r0 * g.wo * g.out;
        if (transposed)
            gemm(Trans::yes, conv2d_gather(g, x, r0, r1, s, pool), Trans::no, width, g.out, m, T(1), dyb, g.out, r0 == 0 ? T(0) : T(1),
                 s.aux.data(), g.out, pool);
        else gemm(Trans::yes, g.out, width, m, T(1), dyb, g.out, conv2d_gather(g, x, r0, r1, s, pool), T(1), dw, width, pool);
    }
    if (transposed)
        for (std::size_t o = 0; o < g.out; ++o)
            for (std::size_t j = 0; j < width; ++j) dw[o * width + j] += s.aux[j * g.out + o];
    if (!dx) return;
    if (g.stride == 1 && g.pad < g.k) {
        // A stride-1 conv's dx is the stride-1 conv of dy, padded K-1-P, with the kernel turned 180
        // degrees and its in/out channels swapped. As the GEMM's (K*K*Out, C) operand, its row
        // (kh, kw, o) is w[o, K-1-kh, K-1-kw, :], a contiguous run of w: whole-row copies.
        const Conv2dGeometry t{g.ho, g.wo, g.out, g.h, g.w, g.c, g.k, 1, g.k - 1 - g.pad};
        const std::size_t kk = g.k * g.k;
        s.aux.resize(std::max(s.aux.size(), kk * g.out * g.c));
        for (std::size_t q = 0; q < kk; ++q)
            for (std::size_t o = 0; o < g.out; ++o) std::copy_n(w + (o * kk + kk - 1 - q) * g.c, g.c, s.aux.data() + (q * g.out + o) * g.c);
        const std::size_t t_rows = batch * g.h, t_block = conv2d_block_rows(t, t_rows, threads);
        for (std::size_t r0 = 0; r0 < t_rows; r0 += t_block) {
            const std::size_t r1 = std::min(t_rows, r0 + t_block), m = (r1 - r0) * g.w;
            gemm(Trans::no, conv2d_gather(t, dy, r0, r1, s, pool), Trans::no, m, g.c, t.col_width(), T(1), s.aux.data(), g.c, T(0),
                 dx + r0 * g.w * g.c, g.c, pool);
        }
        return;
    }
    // Strided: d loss / d col a block at a time, scattered back (col2im).
    std::fill_n(dx, batch * g.h * g.w * g.c, T(0));
    s.aux.resize(std::max(s.aux.size(), block * g.wo * width));
    for (std::size_t r0 = 0; r0 < rows; r0 += block) {
        const std::size_t r1 = std::min(rows, r0 + block), m = (r1 - r0) * g.wo;
        gemm(Trans::no, Trans::no, m, width, g.out, T(1), dy + r0 * g.wo * g.out, g.out, w, width, T(0), s.aux.data(), width, pool);
        conv2d_col2im_add(g, s.aux.data(), r0, r1, dx, pool);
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
    using Cache = detail::Conv2dScratch<T>;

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
                               cache, ctx.pool);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& cache, Context& ctx)
    {
        PARALLAX_ASSERT(dy.batch() == x.batch(), "parallax::Conv2d: dy must hold as many samples as x");
        dx.resize(x.batch());
        detail::conv2d_backward(geometry, x.batch(), x.data(), weight.data(), dy.data(), dx.data(), weight.grad.data(),
                                HasBias ? bias.grad.data() : nullptr, cache, ctx.pool);
    }

    // backward without dx: for a net's first layer, whose input (the image) needs no gradient.
    void backward_parameters(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                             Cache& cache, Context& ctx)
    {
        PARALLAX_ASSERT(dy.batch() == x.batch(), "parallax::Conv2d: dy must hold as many samples as x");
        detail::conv2d_backward(geometry, x.batch(), x.data(), weight.data(), dy.data(), static_cast<T*>(nullptr),
                                weight.grad.data(), HasBias ? bias.grad.data() : nullptr, cache, ctx.pool);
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
