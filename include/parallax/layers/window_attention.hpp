// parallax/layers/window_attention.hpp: (shifted) window multi-head self-attention of Swin (Liu et al. 2021, Eq. 4).
//
// Input and output are token maps Shape<H, W, C>. qkv and proj are per-token Linears, and a cyclic
// shift plus window partition is only a permutation of tokens, so both Linears run as one GEMM over
// every token of the batch, and the permutation lives in an index table: window w's token n is
// token `window_token[w * N + n]` of the unshifted map. Per window and head, softmax(q k^T * d^-1/2
// + relative-position bias + shift mask) v runs on N x N tiles (N = window^2) held on the stack.
// The shift mask is -100 between tokens of different regions, as the thesis code (SPEC §1.1).
// Window clamp: if min(H, W) <= window, the window becomes min(H, W) and the shift 0.
//   WindowAttention<3, 8, 4>::bind<Shape<32, 32, 96>> attn;   // 3 heads, window 8, shift 4
#pragma once

#include "parallax/core/gemm.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/linear.hpp"

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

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
}  // namespace detail

template <ShapeType InShape, std::size_t Heads, std::size_t Window, std::size_t Shift, class T = float>
struct WindowAttentionLayer {
    static_assert(InShape::rank == 3, "parallax::WindowAttention: input must be a token map Shape<H, W, C>");
    static constexpr std::size_t height = InShape::dim(0), width = InShape::dim(1), channels = InShape::dim(2);
    static constexpr std::size_t heads = Heads;
    static constexpr std::size_t window = detail::clamped_window(height, width, Window);
    static constexpr std::size_t shift = detail::clamped_shift(height, width, Window, Shift);
    static_assert(channels % Heads == 0, "parallax::WindowAttention: channels must be divisible by the number of heads");
    static_assert(height % window == 0 && width % window == 0,
                  "parallax::WindowAttention: H and W must be multiples of the window size (pick an image size or window that divides every stage)");
    static_assert(shift < window, "parallax::WindowAttention: the shift must be smaller than the window");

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

    struct Cache {
        Tensor<Shape<tokens, 3 * channels>, T> qkv;     // per token [q | k | v]
        Tensor<Shape<tokens, channels>, T> attended;    // softmax(...) v, per token, before proj
        Tensor<Shape<windows, Heads, window_tokens, window_tokens>, T> probs;  // softmax rows per window and head
        Tensor<Shape<tokens, channels>, T> dattended;
        Tensor<Shape<tokens, 3 * channels>, T> dqkv;
        Tensor<Shape<tokens, channels>, T> dx_proj;     // unused input-grad slot of proj's backward
    };

    // Window w, in-window token n -> token index in the unshifted map (torch.roll by -shift, then partition).
    static constexpr auto window_token = [] {
        std::array<std::uint32_t, tokens> idx{};
        for (std::size_t w = 0; w < windows; ++w)
            for (std::size_t n = 0; n < window_tokens; ++n) {
                const std::size_t r = (w / (width / window)) * window + n / window;
                const std::size_t c = (w % (width / window)) * window + n % window;
                idx[w * window_tokens + n] = std::uint32_t(((r + shift) % height) * width + (c + shift) % width);
            }
        return idx;
    }();
    // Region label (0..8) of every position on the shifted canvas, in window order; tokens of
    // different regions may not attend to each other.
    static constexpr auto region = [] {
        std::array<std::uint8_t, tokens> lab{};
        auto band = [](std::size_t x, std::size_t extent) -> std::uint8_t {
            return x < extent - window ? 0 : (x < extent - shift ? 1 : 2);
        };
        for (std::size_t w = 0; w < windows; ++w)
            for (std::size_t n = 0; n < window_tokens; ++n) {
                const std::size_t r = (w / (width / window)) * window + n / window;
                const std::size_t c = (w % (width / window)) * window + n % window;
                lab[w * window_tokens + n] = std::uint8_t(band(r, height) * 3 + band(c, width));
            }
        return lab;
    }();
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

        const auto bias = dense_bias();
        parallel_for(ctx.pool, batch * windows, [&](std::size_t begin, std::size_t end) {
            for (std::size_t bw = begin; bw < end; ++bw) attend_window(bw / windows, bw % windows, bias, cache);
        });

        y.resize(batch);
        auto y_tokens = y.template reshape<Shape<tokens, channels>>();
        typename decltype(proj)::Cache none2;
        proj.forward(cache.attended, y_tokens, none2, ctx);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& cache, Context& ctx)
    {
        const std::size_t batch = x.batch();
        cache.dattended.resize(batch);
        cache.dqkv.resize(batch);
        const auto dy_tokens = dy.template reshape<Shape<tokens, channels>>();
        typename decltype(proj)::Cache none;
        proj.backward(cache.attended, cache.attended, dy_tokens, cache.dattended, none, ctx);

        // Bias-table gradients are summed per thread chunk, then reduced in chunk order (deterministic).
        const std::size_t chunks = ctx.pool ? std::min(ctx.pool->size(), batch * windows) : 1;
        std::vector<std::vector<double>> dbias(chunks, std::vector<double>(Heads * window_tokens * window_tokens, 0.0));
        parallel_for(ctx.pool, chunks, [&](std::size_t c0, std::size_t c1) {
            for (std::size_t c = c0; c < c1; ++c) {
                const std::size_t begin = c * batch * windows / chunks, end = (c + 1) * batch * windows / chunks;
                for (std::size_t bw = begin; bw < end; ++bw) attend_window_backward(bw / windows, bw % windows, cache, dbias[c]);
            }
        });
        T* table_grad = relative_position_bias_table.grad.data();
        for (const auto& part : dbias)
            for (std::size_t h = 0; h < Heads; ++h)
                for (std::size_t ij = 0; ij < window_tokens * window_tokens; ++ij)
                    table_grad[bias_index[ij] * Heads + h] += T(part[h * window_tokens * window_tokens + ij]);

        dx.resize(batch);
        auto dx_tokens = Tensor<Shape<tokens, channels>, T>::view(dx.data(), batch);
        const auto x_tokens = x.template reshape<Shape<tokens, channels>>();
        typename decltype(qkv)::Cache none2;
        qkv.backward(x_tokens, cache.qkv, cache.dqkv, dx_tokens, none2, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        f(std::string_view("relative_position_bias_table"), relative_position_bias_table);
        qkv.visit_parameters(prefixed("qkv", f));
        proj.visit_parameters(prefixed("proj", f));
    }

private:
    using TileNN = Eigen::Matrix<T, int(window_tokens), int(window_tokens), Eigen::RowMajor>;
    using TileND = Eigen::Matrix<T, int(window_tokens), int(head_dim), Eigen::RowMajor>;
    using Bias = std::vector<T>;  // (heads, N, N): the table expanded once per call

    Bias dense_bias() const
    {
        Bias b(Heads * window_tokens * window_tokens);
        const T* table = relative_position_bias_table.data();
        for (std::size_t h = 0; h < Heads; ++h)
            for (std::size_t ij = 0; ij < window_tokens * window_tokens; ++ij)
                b[h * window_tokens * window_tokens + ij] = table[bias_index[ij] * Heads + h];
        return b;
    }

    static T mask(std::size_t w, std::size_t i, std::size_t j) noexcept
    {
        if constexpr (shift == 0) return T(0);
        else return region[w * window_tokens + i] == region[w * window_tokens + j] ? T(0) : T(-100);
    }

    // Gathers head h of q, k or v (part 0, 1, 2) of window w into a tile.
    static void gather(const T* qkv_sample, std::size_t w, std::size_t h, std::size_t part, TileND& tile) noexcept
    {
        for (std::size_t n = 0; n < window_tokens; ++n) {
            const T* src = qkv_sample + std::size_t(window_token[w * window_tokens + n]) * 3 * channels + part * channels + h * head_dim;
            for (std::size_t d = 0; d < head_dim; ++d) tile(Eigen::Index(n), Eigen::Index(d)) = src[d];
        }
    }

    void attend_window(std::size_t b, std::size_t w, const Bias& bias, Cache& cache) const
    {
        const T scale = T(1) / std::sqrt(T(head_dim));
        const T* qkv_sample = cache.qkv.sample(b);
        T* out = cache.attended.sample(b);
        TileND q, k, v, o;
        for (std::size_t h = 0; h < Heads; ++h) {
            gather(qkv_sample, w, h, 0, q);
            gather(qkv_sample, w, h, 1, k);
            gather(qkv_sample, w, h, 2, v);
            Eigen::Map<TileNN> p(cache.probs.sample(b) + (w * Heads + h) * window_tokens * window_tokens);
            p.noalias() = (q * scale) * k.transpose();
            const T* bh = bias.data() + h * window_tokens * window_tokens;
            for (std::size_t i = 0; i < window_tokens; ++i) {
                T* row = p.data() + i * window_tokens;
                T mx = -std::numeric_limits<T>::infinity();
                for (std::size_t j = 0; j < window_tokens; ++j) {
                    row[j] += bh[i * window_tokens + j] + mask(w, i, j);
                    mx = std::max(mx, row[j]);
                }
                T sum = 0;
                for (std::size_t j = 0; j < window_tokens; ++j) sum += (row[j] = std::exp(row[j] - mx));
                const T inv = T(1) / sum;
                for (std::size_t j = 0; j < window_tokens; ++j) row[j] *= inv;
            }
            o.noalias() = p * v;
            for (std::size_t n = 0; n < window_tokens; ++n) {
                T* dst = out + std::size_t(window_token[w * window_tokens + n]) * channels + h * head_dim;
                for (std::size_t d = 0; d < head_dim; ++d) dst[d] = o(Eigen::Index(n), Eigen::Index(d));
            }
        }
    }

    void attend_window_backward(std::size_t b, std::size_t w, Cache& cache, std::vector<double>& dbias) const
    {
        const T scale = T(1) / std::sqrt(T(head_dim));
        const T* qkv_sample = cache.qkv.sample(b);
        const T* dout = cache.dattended.sample(b);
        T* dqkv = cache.dqkv.sample(b);
        TileND q, k, v, d_o, dq, dk, dv;
        TileNN dp;
        for (std::size_t h = 0; h < Heads; ++h) {
            gather(qkv_sample, w, h, 0, q);
            gather(qkv_sample, w, h, 1, k);
            gather(qkv_sample, w, h, 2, v);
            for (std::size_t n = 0; n < window_tokens; ++n) {
                const T* src = dout + std::size_t(window_token[w * window_tokens + n]) * channels + h * head_dim;
                for (std::size_t d = 0; d < head_dim; ++d) d_o(Eigen::Index(n), Eigen::Index(d)) = src[d];
            }
            Eigen::Map<const TileNN> p(cache.probs.sample(b) + (w * Heads + h) * window_tokens * window_tokens);
            dv.noalias() = p.transpose() * d_o;
            dp.noalias() = d_o * v.transpose();
            // Softmax backward: ds_ij = p_ij (dp_ij - sum_k p_ik dp_ik); ds is also d(bias).
            double* db = dbias.data() + h * window_tokens * window_tokens;
            for (std::size_t i = 0; i < window_tokens; ++i) {
                T dot = 0;
                for (std::size_t j = 0; j < window_tokens; ++j) dot += p(Eigen::Index(i), Eigen::Index(j)) * dp(Eigen::Index(i), Eigen::Index(j));
                for (std::size_t j = 0; j < window_tokens; ++j) {
                    T& s = dp(Eigen::Index(i), Eigen::Index(j));
                    s = p(Eigen::Index(i), Eigen::Index(j)) * (s - dot);
                    db[i * window_tokens + j] += double(s);
                }
            }
            dq.noalias() = (dp * k) * scale;
            dk.noalias() = (dp.transpose() * q) * scale;
            for (std::size_t n = 0; n < window_tokens; ++n) {
                T* dst = dqkv + std::size_t(window_token[w * window_tokens + n]) * 3 * channels + h * head_dim;
                for (std::size_t d = 0; d < head_dim; ++d) {
                    dst[d] = dq(Eigen::Index(n), Eigen::Index(d));
                    dst[channels + d] = dk(Eigen::Index(n), Eigen::Index(d));
                    dst[2 * channels + d] = dv(Eigen::Index(n), Eigen::Index(d));
                }
            }
        }
    }
};

template <std::size_t Heads, std::size_t Window, std::size_t Shift = 0>
struct WindowAttention {
    template <ShapeType InShape, class T = float>
    using bind = WindowAttentionLayer<InShape, Heads, Window, Shift, T>;
};

}  // namespace parallax
