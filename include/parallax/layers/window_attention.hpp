// parallax/layers/window_attention.hpp: (shifted) window multi-head self-attention of Swin (Liu et al. 2021, Eq. 4).
//
// Input and output are token maps Shape<H, W, C>. qkv and proj are per-token Linears over every token
// of the batch (one GEMM each); the cyclic shift and window partition are a permutation of tokens,
// an index table (`window_token[w * N + n]`). Per window and head, softmax(q k^T d^-1/2 + bias + mask) v
// runs fused on padded tiles (detail/window_attention_kernels.hpp: xsimd tile products, vectorised
// exp), with bias + mask precombined per mask class; the mask is -100 across regions (SPEC §1.1).
// Window clamp: if min(H, W) <= window, the window becomes min(H, W) and the shift 0.
//   WindowAttention<3, 8, 4>::bind<Shape<32, 32, 96>> attn;   // 3 heads, window 8, shift 4
//   attn.forward(x, y, cache, ctx);
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/core/workspace.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/detail/window_attention_kernels.hpp"
#include "parallax/layers/linear.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace parallax {

namespace detail {
// The window and shift after Swin's clamp rule (SwinTransformerBlock.__init__).
constexpr std::size_t clamped_window(std::size_t h, std::size_t w, std::size_t window)
{
    return std::min(h, w) <= window ? std::min(h, w) : window;
}
constexpr std::size_t clamped_shift(std::size_t h, std::size_t w, std::size_t window, std::size_t shift)
{
    return std::min(h, w) <= window ? 0 : shift;
}

// A (height, width) map cut into window x window windows after a cyclic shift by `shift` (torch.roll
// by -shift): window w's token n -> its index in the unshifted map, and the region label (0..8) of
// its position on the shifted canvas. Out of line, its sizes at run time: one compiled copy for
// every stage (as template constants, each stage's loops were unrolled apart).
PARALLAX_NOINLINE inline void window_tables(std::size_t height, std::size_t width, std::size_t window, std::size_t shift,
                                             std::uint32_t* window_token, std::uint8_t* region) noexcept
{
    auto band = [&](std::size_t x, std::size_t extent) -> std::uint8_t { return x < extent - window ? 0 : (x < extent - shift ? 1 : 2); };
    const std::size_t per_row = width / window, window_tokens = window * window;
    for (std::size_t w = 0; w < height * width / window_tokens; ++w)
        for (std::size_t n = 0; n < window_tokens; ++n) {
            const std::size_t r = (w / per_row) * window + n / window, c = (w % per_row) * window + n % window;
            window_token[w * window_tokens + n] = std::uint32_t(((r + shift) % height) * width + (c + shift) % width);
            region[w * window_tokens + n] = std::uint8_t(band(r, height) * 3 + band(c, width));
        }
}

// The additive term of every (mask class, head) score tile: table[bias_index[i n + j] heads + h], -100
// where query i and key j lie in different regions (labels[class], when masked), -inf on the padding
// columns j >= n of rows np long. Out of line with its sizes at run time, as window_bias_grad: once per
// call, not per window.
template <class T>
PARALLAX_NOINLINE void window_bias(T* out, const T* table, const std::uint16_t* bias_index, const std::uint8_t* const* labels,
                                   std::size_t classes, std::size_t heads, std::size_t n, std::size_t np, bool masked) noexcept
{
    for (std::size_t cls = 0; cls < classes; ++cls) {
        const std::uint8_t* lab = labels[cls];
        for (std::size_t h = 0; h < heads; ++h)
            for (std::size_t i = 0; i < n; ++i, out += np)
                for (std::size_t j = 0; j < np; ++j) {
                    if (j >= n) out[j] = -std::numeric_limits<T>::infinity();
                    else out[j] = table[bias_index[i * n + j] * heads + h] + (masked && lab[i] != lab[j] ? T(-100) : T(0));
                }
    }
}
// table_grad[bias_index[i n + j] heads + h] += each chunk's dS sums (chunks, heads, n, np), in chunk order.
template <class T>
PARALLAX_NOINLINE void window_bias_grad(T* table_grad, const T* dbias, std::size_t chunks, const std::uint16_t* bias_index, std::size_t heads,
                                        std::size_t n, std::size_t np) noexcept
{
    for (std::size_t c = 0; c < chunks; ++c)
        for (std::size_t h = 0; h < heads; ++h) {
            const T* part = dbias + (c * heads + h) * n * np;
            for (std::size_t i = 0; i < n; ++i)
                for (std::size_t j = 0; j < n; ++j) table_grad[bias_index[i * n + j] * heads + h] += part[i * np + j];
        }
}

// WindowAttention but its shift: the shift only changes which tokens a window holds and its masks
// (tables built by the constructor), so a stage's plain and shifted blocks, which alternate, run
// one compiled copy of the code instead of one per shift (half of its compile time).
template <ShapeType InShape, std::size_t Heads, std::size_t Window, class T>
struct WindowAttentionCore {
    static_assert(InShape::rank == 3, "parallax::WindowAttention: input must be a token map Shape<H, W, C>");
    static constexpr std::size_t height = InShape::dim(0), width = InShape::dim(1), channels = InShape::dim(2);
    static constexpr std::size_t heads = Heads;
    static constexpr std::size_t window = clamped_window(height, width, Window);
    static_assert(channels % Heads == 0, "parallax::WindowAttention: channels must be divisible by the number of heads");
    static_assert(height % window == 0 && width % window == 0,
                  "parallax::WindowAttention: H and W must be multiples of the window size (pick an image size or window that divides every stage)");

    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::size_t head_dim = channels / Heads;
    static constexpr std::size_t tokens = height * width;                  // L
    static constexpr std::size_t window_tokens = window * window;         // N
    static constexpr std::size_t windows = tokens / window_tokens;        // nW
    static constexpr std::size_t table_size = (2 * window - 1) * (2 * window - 1);
    static constexpr std::uint32_t version = 1;

    LinearLayer<Shape<tokens, channels>, 3 * channels, true, T> qkv;      // (3C, C): rows [q | k | v], head h owns h*d..h*d+d
    LinearLayer<Shape<tokens, channels>, channels, true, T> proj;         // (C, C)
    Param<Shape<table_size, Heads>, T> relative_position_bias_table;      // ((2w-1)^2, heads)

    using tiles = TileLayout<T, window_tokens, head_dim>;  // padded per-(window, head) tiles
    static constexpr std::size_t padded_tokens = tiles::np;

    struct Cache {
        Tensor<Shape<tokens, 3 * channels>, T> qkv;     // per token [q | k | v]
        Tensor<Shape<tokens, channels>, T> attended;    // softmax(...) v, per token, before proj
        Tensor<Shape<windows, Heads, window_tokens, padded_tokens>, T> probs;  // softmax rows per window and head (padding 0)
        Tensor<Shape<Heads, window_tokens, padded_tokens>, T> bias;  // bias + mask, -inf on padding (batch = mask classes)
        Tensor<Shape<12 * tiles::tile>, T> scratch;     // one set of tiles per thread chunk (batch = chunks)
        Tensor<Shape<Heads, window_tokens, padded_tokens>, T> dbias;  // per-chunk sums of dS (batch = chunks)
    };

    // Window w, in-window token n -> token index in the unshifted map (torch.roll by -shift, then partition).
    std::array<std::uint32_t, tokens> window_token{};
    // Region label (0..8) of every position on the shifted canvas, in window order; tokens of
    // different regions may not attend to each other.
    std::array<std::uint8_t, tokens> region{};
    // Query i, key j -> row of the bias table: (dh + w - 1) * (2w - 1) + (dw + w - 1), d = coord_i - coord_j.
    static constexpr auto bias_index = [] {
        std::array<std::uint16_t, window_tokens * window_tokens> idx{};
        for (std::size_t i = 0; i < window_tokens; ++i)
            for (std::size_t j = 0; j < window_tokens; ++j) {
                const std::size_t dh = i / window + window - 1 - j / window;
                const std::size_t dw = i % window + window - 1 - j % window;
                idx[i * window_tokens + j] = std::uint16_t(dh * (2 * window - 1) + dw);
            }
        return idx;
    }();

    // shift: after the clamp rule (WindowAttentionLayer::shift).
    explicit WindowAttentionCore(std::size_t shift) : shift_(shift)
    {
        PARALLAX_ASSERT(shift < window, "parallax::WindowAttention: the shift must be smaller than the window");
        window_tables(height, width, window, shift, window_token.data(), region.data());
    }

    // timm: Linear weights trunc_normal(std 0.02) with bias 0, bias table trunc_normal(0.02), truncation at +-2 (absolute).
    void init(Rng& rng)
    {
        Rng a = rng.split(0), b = rng.split(1), c = rng.split(2);
        fill_truncated_normal(qkv.weight.value, a, T(0), T(0.02), T(-2), T(2));
        qkv.bias.value.zero();
        fill_truncated_normal(proj.weight.value, b, T(0), T(0.02), T(-2), T(2));
        proj.bias.value.zero();
        fill_truncated_normal(relative_position_bias_table.value, c, T(0), T(0.02), T(-2), T(2));
    }

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& cache, Context& ctx) const
    {
        const std::size_t batch = x.batch();
        auto x_tokens = x.template reshape<Shape<tokens, channels>>();
        cache.qkv.resize(batch);
        cache.attended.resize(batch);
        cache.probs.resize(batch);
        typename decltype(qkv)::Cache none;
        qkv.forward(x_tokens, cache.qkv, none, ctx);

        build_bias(cache.bias);
        const std::size_t items = batch * windows, chunks = kernels::chunk_count(ctx.pool, items, 1);
        cache.scratch.resize(chunks);
        kernels::for_chunks(ctx.pool, items, chunks, [&](std::size_t c, std::size_t begin, std::size_t end) {
            for (std::size_t bw = begin; bw < end; ++bw) attend_window(bw / windows, bw % windows, cache, cache.scratch.sample(c));
        });

        y.resize(batch);
        auto y_tokens = y.template reshape<Shape<tokens, channels>>();
        typename decltype(proj)::Cache none2;
        proj.forward(cache.attended, y_tokens, none2, ctx);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& cache, Context& ctx)
    {
        PARALLAX_ASSERT(cache.probs.batch() == x.batch(),
                        "parallax::WindowAttention: backward needs the cache of a forward on the same batch");
        const std::size_t batch = x.batch();
        Workspace::Frame frame;  // gradients of the projections' inputs: this call only
        auto dattended = frame.take<Shape<tokens, channels>, T>(batch);
        auto dqkv = frame.take<Shape<tokens, 3 * channels>, T>(batch);
        const auto dy_tokens = dy.template reshape<Shape<tokens, channels>>();
        typename decltype(proj)::Cache none;
        proj.backward(cache.attended, cache.attended, dy_tokens, dattended, none, ctx);

        // Bias-table gradients are summed per thread chunk, then reduced in chunk order (deterministic).
        const std::size_t items = batch * windows, chunks = kernels::chunk_count(ctx.pool, items, 1);
        cache.scratch.resize(chunks);
        cache.dbias.resize(chunks);
        cache.dbias.zero();
        kernels::for_chunks(ctx.pool, items, chunks, [&](std::size_t c, std::size_t begin, std::size_t end) {
            for (std::size_t bw = begin; bw < end; ++bw)
                attend_window_backward(bw / windows, bw % windows, cache, dattended.sample(bw / windows), dqkv.sample(bw / windows),
                                       cache.scratch.sample(c), cache.dbias.sample(c));
        });
        window_bias_grad(relative_position_bias_table.grad.data(), cache.dbias.data(), chunks, bias_index.data(), Heads, window_tokens,
                         padded_tokens);

        dx.resize(batch);
        auto dx_tokens = Tensor<Shape<tokens, channels>, T>::view(dx.data(), batch);
        const auto x_tokens = x.template reshape<Shape<tokens, channels>>();
        typename decltype(qkv)::Cache none2;
        qkv.backward(x_tokens, cache.qkv, dqkv, dx_tokens, none2, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        f(std::string_view("relative_position_bias_table"), relative_position_bias_table);
        qkv.visit_parameters(prefixed("qkv", f));
        proj.visit_parameters(prefixed("proj", f));
    }

private:
    std::size_t shift_;
    static constexpr std::size_t window_cols = width / window, window_rows = height / window;
    // With a shift, only the last window row and column see the wrap-around regions, so every
    // window shares its mask with one of four: (0, 0), (0, last), (last, 0), (last, last).
    std::size_t mask_classes() const noexcept { return shift_ == 0 ? 1 : 4; }  // inner, last column, last row, corner
    std::size_t mask_class(std::size_t w) const noexcept
    {
        if (shift_ == 0) return 0;
        return (w / window_cols == window_rows - 1 ? 2 : 0) + (w % window_cols == window_cols - 1 ? 1 : 0);
    }
    static constexpr std::size_t class_window(std::size_t cls) noexcept
    {
        return (cls & 2 ? (window_rows - 1) * window_cols : 0) + (cls & 1 ? window_cols - 1 : 0);
    }

    // (class, head, i, j): table[bias_index] + mask (-100 across regions, SPEC §1.1), -inf on padding.
    void build_bias(Tensor<Shape<Heads, window_tokens, padded_tokens>, T>& bias) const
    {
        bias.resize(mask_classes());
        std::array<const std::uint8_t*, 4> labels{};
        for (std::size_t cls = 0; cls < mask_classes(); ++cls) labels[cls] = region.data() + class_window(cls) * window_tokens;
        window_bias(bias.data(), relative_position_bias_table.data(), bias_index.data(), labels.data(), mask_classes(), Heads, window_tokens,
                    padded_tokens, shift_ > 0);
    }

    void attend_window(std::size_t b, std::size_t w, Cache& cache, T* scratch) const
    {
        constexpr std::size_t N = window_tokens, D = head_dim, np = tiles::np, dp = tiles::dp;
        const T scale = T(1) / std::sqrt(T(head_dim));
        const T* qkv_sample = cache.qkv.sample(b);
        T* out = cache.attended.sample(b);
        T *q = scratch, *kt = q + tiles::tile, *v = kt + tiles::tile, *o = v + tiles::tile;
        const std::uint32_t* tok = window_token.data() + w * N;
        const T* bias = cache.bias.data() + mask_class(w) * Heads * N * np;
        std::array<const T*, N> rows;  // the window's tokens in the qkv map
        for (std::size_t n = 0; n < N; ++n) rows[n] = qkv_sample + std::size_t(tok[n]) * 3 * channels;
        for (std::size_t h = 0; h < Heads; ++h) {
            // Row copies of q and v vectorise; only k is transposed (key j's features down column j).
            for (std::size_t n = 0; n < N; ++n) {
                const T* src = rows[n] + h * D;
                for (std::size_t e = 0; e < D; ++e) q[n * dp + e] = src[e] * scale;
                for (std::size_t e = 0; e < D; ++e) v[n * dp + e] = src[2 * channels + e];
            }
            for (std::size_t n = 0; n < N; ++n)
                for (std::size_t e = 0; e < D; ++e) kt[e * np + n] = rows[n][channels + h * D + e];
            T* p = cache.probs.sample(b) + (w * Heads + h) * N * np;
            attention_forward<T, N, D>(q, kt, v, bias + h * N * np, p, o);
            for (std::size_t n = 0; n < N; ++n) {
                T* dst = out + std::size_t(tok[n]) * channels + h * D;
                for (std::size_t e = 0; e < D; ++e) dst[e] = o[n * dp + e];
            }
        }
    }

    // dout_sample: d loss / d attended of sample b; dqkv: its d loss / d qkv, written for window w's tokens.
    void attend_window_backward(std::size_t b, std::size_t w, Cache& cache, const T* dout_sample, T* dqkv, T* scratch, T* dbias) const
    {
        constexpr std::size_t N = window_tokens, D = head_dim, np = tiles::np, dp = tiles::dp, ts = tiles::tile;
        const T scale = T(1) / std::sqrt(T(head_dim));
        const T* qkv_sample = cache.qkv.sample(b);
        // Tiles 0-3 are the forward's; each tile keeps one layout, so its padding stays zero.
        T *q = scratch + 4 * ts, *k = q + ts, *vt = k + ts, *dout = vt + ts, *ds = dout + ts, *dq = ds + ts, *dk = dq + ts, *dv = dk + ts;
        const std::uint32_t* tok = window_token.data() + w * N;
        std::array<const T*, N> rows;
        for (std::size_t n = 0; n < N; ++n) rows[n] = qkv_sample + std::size_t(tok[n]) * 3 * channels;
        for (std::size_t h = 0; h < Heads; ++h) {
            for (std::size_t n = 0; n < N; ++n) {
                const T* src = rows[n] + h * D;
                const T* g = dout_sample + std::size_t(tok[n]) * channels + h * D;
                for (std::size_t e = 0; e < D; ++e) q[n * dp + e] = src[e] * scale;
                for (std::size_t e = 0; e < D; ++e) k[n * dp + e] = src[channels + e];
                for (std::size_t e = 0; e < D; ++e) dout[n * dp + e] = g[e];
            }
            for (std::size_t n = 0; n < N; ++n)
                for (std::size_t e = 0; e < D; ++e) vt[e * np + n] = rows[n][2 * channels + h * D + e];
            const T* p = cache.probs.sample(b) + (w * Heads + h) * N * np;
            attention_backward<T, N, D>(q, k, vt, p, dout, ds, dbias + h * N * np, dq, dk, dv);
            for (std::size_t n = 0; n < N; ++n) {
                T* dst = dqkv + std::size_t(tok[n]) * 3 * channels + h * D;
                for (std::size_t e = 0; e < D; ++e) dst[e] = dq[n * dp + e] * scale;
                for (std::size_t e = 0; e < D; ++e) dst[channels + e] = dk[n * dp + e];
                for (std::size_t e = 0; e < D; ++e) dst[2 * channels + e] = dv[n * dp + e];
            }
        }
    }
};

}  // namespace detail

template <ShapeType InShape, std::size_t Heads, std::size_t Window, std::size_t Shift, class T = float>
struct WindowAttentionLayer : detail::WindowAttentionCore<InShape, Heads, Window, T> {
    using Core = detail::WindowAttentionCore<InShape, Heads, Window, T>;
    static constexpr std::size_t shift = detail::clamped_shift(InShape::dim(0), InShape::dim(1), Window, Shift);
    static_assert(shift < Core::window, "parallax::WindowAttention: the shift must be smaller than the window");
    WindowAttentionLayer() : Core(shift) {}
};

template <std::size_t Heads, std::size_t Window, std::size_t Shift = 0>
struct WindowAttention {
    template <ShapeType InShape, class T = float>
    using bind = WindowAttentionLayer<InShape, Heads, Window, Shift, T>;
};

}  // namespace parallax
