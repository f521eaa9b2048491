// parallax/core/kernels.hpp: elementwise and row kernels (activations, axpy, LayerNorm rows).
//
// Every kernel takes raw pointers and a run-time length and is templated on the scalar only, so
// instantiations grow with layer kinds, not shapes. `kernels::reference::f` is the scalar loop that
// defines f; `kernels::f` runs an xsimd::default_arch version of it when xsimd has a register for T
// on the target (SSE2/AVX/AVX-512/NEON), and the reference otherwise or under PARALLAX_NO_SIMD.
// GELU is exact (erf), as torch.nn.GELU(); LayerNorm rows use a biased variance, as torch.nn.LayerNorm.
//   parallax::kernels::gelu_forward(x.data(), y.data(), x.size());
//   auto st = parallax::kernels::layer_norm_row_forward(row, w, b, out, C, 1e-5f);   // st.mean, st.rstd
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/detail/simd_include.hpp"
#include "parallax/core/thread_pool.hpp"


#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace parallax::kernels {

// Mean and reciprocal standard deviation of one normalised row, kept for the backward pass.
template <class T>
struct RowStats {
    T mean;
    T rstd;
};

// Elements per block below which fanning out to the pool costs more than it saves.
inline constexpr std::size_t parallel_grain = std::size_t{1} << 14;

// f(begin, end) over [0, n) in blocks of at least `grain` elements, across the pool when there is
// one. Blocks depend only on n, grain and the pool size, so results are the same for a thread count.
template <class F>
void for_blocks(ThreadPool* pool, std::size_t n, std::size_t grain, F&& f)
{
    if (n == 0) return;
    const std::size_t blocks = (n + grain - 1) / grain;
    if (!pool || blocks <= 1) {
        f(std::size_t{0}, n);
        return;
    }
    pool->parallel_for(blocks, [&](std::size_t b0, std::size_t b1) { f(b0 * grain, std::min(n, b1 * grain)); });
}

// Reductions (a parameter gradient summed over rows) need one partial result per chunk:
// chunk_count says how many chunks for_chunks will use (one per pool thread at most, each at least
// `grain` items), and for_chunks calls f(chunk, begin, end). Partials summed in chunk order give
// the same bits for the same thread count.
inline std::size_t chunk_count(const ThreadPool* pool, std::size_t n, std::size_t grain)
{
    const std::size_t by_grain = (n + grain - 1) / grain;
    return std::max<std::size_t>(1, std::min(pool ? pool->size() : 1, by_grain));
}
template <class F>
void for_chunks(ThreadPool* pool, std::size_t n, std::size_t chunks, F&& f)
{
    auto run = [&](std::size_t c0, std::size_t c1) {
        for (std::size_t c = c0; c < c1; ++c) f(c, c * n / chunks, (c + 1) * n / chunks);
    };
    if (!pool || chunks <= 1) run(0, chunks);
    else pool->parallel_for(chunks, run);
}

namespace reference {

template <class T>
void relu_forward(const T* x, T* y, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) y[i] = x[i] < T(0) ? T(0) : x[i];  // NaN passes, as torch.relu
}

// One step of a running argmax (max pooling): where x[i] beats best[i], or is NaN (torch's rule:
// `val > max || isnan(val)`, so a NaN wins and stays), best[i] = x[i] and arg[i] = index + i.
template <class T>
void argmax_step(const T* x, std::uint32_t index, T* best, std::uint32_t* arg, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) {
        const bool take = x[i] > best[i] || x[i] != x[i];
        best[i] = take ? x[i] : best[i];
        arg[i] = take ? index + std::uint32_t(i) : arg[i];
    }
}
// The gradient at 0 is 0 and NaN passes the gradient, as PyTorch's threshold_backward.
template <class T>
void relu_backward(const T* x, const T* dy, T* dx, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) dx[i] = x[i] <= T(0) ? T(0) : dy[i];
}

template <class T>
void gelu_forward(const T* x, T* y, std::size_t n)
{
    const T inv_sqrt2 = T(0.70710678118654752440);
    for (std::size_t i = 0; i < n; ++i) y[i] = T(0.5) * x[i] * (T(1) + std::erf(x[i] * inv_sqrt2));
}
// d/dx x Phi(x) = Phi(x) + x phi(x).
template <class T>
void gelu_backward(const T* x, const T* dy, T* dx, std::size_t n)
{
    const T inv_sqrt2 = T(0.70710678118654752440);
    const T inv_sqrt_2pi = T(0.39894228040143267794);
    for (std::size_t i = 0; i < n; ++i) {
        const T cdf = T(0.5) * (T(1) + std::erf(x[i] * inv_sqrt2));
        const T pdf = std::exp(T(-0.5) * x[i] * x[i]) * inv_sqrt_2pi;
        dx[i] = dy[i] * (cdf + x[i] * pdf);
    }
}
// Both at once, Phi(x) computed once: y = x Phi(x) and dx = dy (Phi(x) + x phi(x)).
template <class T>
void gelu_forward_backward(const T* x, const T* dy, T* y, T* dx, std::size_t n)
{
    const T inv_sqrt2 = T(0.70710678118654752440);
    const T inv_sqrt_2pi = T(0.39894228040143267794);
    for (std::size_t i = 0; i < n; ++i) {
        const T e = std::erf(x[i] * inv_sqrt2);
        y[i] = T(0.5) * x[i] * (T(1) + e);
        const T cdf = T(0.5) * (T(1) + e);
        const T pdf = std::exp(T(-0.5) * x[i] * x[i]) * inv_sqrt_2pi;
        dx[i] = dy[i] * (cdf + x[i] * pdf);
    }
}

template <class T>
void tanh_forward(const T* x, T* y, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) y[i] = std::tanh(x[i]);
}
// From the output: d tanh = 1 - y^2.
template <class T>
void tanh_backward(const T* y, const T* dy, T* dx, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) dx[i] = dy[i] * (T(1) - y[i] * y[i]);
}

// exp(-x) overflows to inf for very negative x, which gives the correct limit 0.
template <class T>
void sigmoid_forward(const T* x, T* y, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) y[i] = T(1) / (T(1) + std::exp(-x[i]));
}
template <class T>
void sigmoid_backward(const T* y, const T* dy, T* dx, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) dx[i] = dy[i] * y[i] * (T(1) - y[i]);
}

// y += a x
template <class T>
void axpy(T a, const T* x, T* y, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) y[i] += a * x[i];
}
// y = a x (y may be x)
template <class T>
void scale(T a, const T* x, T* y, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) y[i] = a * x[i];
}
// y = a + b (y may be a or b)
template <class T>
void add(const T* a, const T* b, T* y, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) y[i] = a[i] + b[i];
}
// y = a * b (y may be a or b)
template <class T>
void mul(const T* a, const T* b, T* y, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) y[i] = a[i] * b[i];
}
// y = x * s + t, elementwise (a per-channel affine map applied to one row)
template <class T>
void mul_add(const T* x, const T* s, const T* t, T* y, std::size_t n)
{
    for (std::size_t i = 0; i < n; ++i) y[i] = x[i] * s[i] + t[i];
}
template <class T>
T sum(const T* x, std::size_t n)
{
    T s = T(0);
    for (std::size_t i = 0; i < n; ++i) s += x[i];
    return s;
}

// y = (x - mean) * rstd * w + b with the biased variance; two passes, so no cancellation.
template <class T>
RowStats<T> layer_norm_row_forward(const T* x, const T* w, const T* b, T* y, std::size_t n, T eps)
{
    T mean = T(0);
    for (std::size_t i = 0; i < n; ++i) mean += x[i];
    mean /= T(n);
    T var = T(0);
    for (std::size_t i = 0; i < n; ++i) var += (x[i] - mean) * (x[i] - mean);
    var /= T(n);
    const T rstd = T(1) / std::sqrt(var + eps);
    for (std::size_t i = 0; i < n; ++i) y[i] = (x[i] - mean) * rstd * w[i] + b[i];
    return {mean, rstd};
}
// dx = rstd (g - mean(g) - xhat mean(g xhat)) with g = dy w; dw += dy xhat, db += dy (llm.c's layernorm_backward).
template <class T>
void layer_norm_row_backward(const T* x, const T* dy, const T* w, RowStats<T> st, T* dx, T* dw, T* db, std::size_t n)
{
    T mean_g = T(0), mean_gx = T(0);
    for (std::size_t i = 0; i < n; ++i) {
        const T xhat = (x[i] - st.mean) * st.rstd;
        const T g = dy[i] * w[i];
        mean_g += g;
        mean_gx += g * xhat;
        dw[i] += dy[i] * xhat;
        db[i] += dy[i];
    }
    mean_g /= T(n);
    mean_gx /= T(n);
    for (std::size_t i = 0; i < n; ++i) {
        const T xhat = (x[i] - st.mean) * st.rstd;
        dx[i] = st.rstd * (dy[i] * w[i] - mean_g - xhat * mean_gx);
    }
}

}  // namespace reference

namespace detail {

#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
template <class T>
inline constexpr bool has_simd = xsimd::has_simd_register<T, xsimd::default_arch>::value;

// The xsimd twins of the reference kernels; only instantiated when has_simd<T>.
PARALLAX_XSIMD_WARNINGS_OFF
namespace fast {

template <class T>
using batch = xsimd::batch<T, xsimd::default_arch>;

// out[i] = vec(in0[i], in1[i], ...) one register at a time, `one` (its scalar twin) on the tail.
template <class T, class Vec, class One, class... In>
PARALLAX_INLINE void map_n(std::size_t n, T* out, Vec&& vec, One&& one, const In*... in)
{
    constexpr std::size_t w = batch<T>::size;
    const std::size_t nv = n - n % w;
    std::size_t i = 0;
    for (; i < nv; i += w) vec(batch<T>::load_unaligned(in + i)...).store_unaligned(out + i);
    for (; i < n; ++i) out[i] = one(in[i]...);
}

// Lane-wise partial sums, so the result differs from the reference in the last bits.
template <class T>
T sum(const T* x, std::size_t n)
{
    constexpr std::size_t w = batch<T>::size;
    const std::size_t nv = n - n % w;
    batch<T> acc(T(0));
    for (std::size_t i = 0; i < nv; i += w) acc += batch<T>::load_unaligned(x + i);
    T s = xsimd::hadd(acc);
    for (std::size_t i = nv; i < n; ++i) s += x[i];
    return s;
}

// Float only: the index lanes are 32-bit, as many as the float lanes (carried as float bits
// through the select, since xsimd 8.1 has no mask cast between the two).
PARALLAX_INLINE void argmax_step(const float* x, std::uint32_t index, float* best, std::uint32_t* arg, std::size_t n)
{
    using B = batch<float>;
    using U = xsimd::batch<std::uint32_t, xsimd::default_arch>;
    constexpr std::size_t w = B::size;
    alignas(64) std::uint32_t lane[w];
    for (std::size_t i = 0; i < w; ++i) lane[i] = std::uint32_t(i);
    const U iota = U::load_aligned(lane);
    std::size_t i = 0;
    for (; i + w <= n; i += w) {
        const B v = B::load_unaligned(x + i), b = B::load_unaligned(best + i);
        const auto take = (v > b) | xsimd::isnan(v);
        const B a = xsimd::bitwise_cast<B>(U::load_unaligned(arg + i));
        const B at = xsimd::bitwise_cast<B>(U(index + std::uint32_t(i)) + iota);
        xsimd::select(take, v, b).store_unaligned(best + i);
        xsimd::bitwise_cast<U>(xsimd::select(take, at, a)).store_unaligned(arg + i);
    }
    reference::argmax_step(x + i, index + std::uint32_t(i), best + i, arg + i, n - i);
}

template <class T>
void relu_forward(const T* x, T* y, std::size_t n)
{
    using B = batch<T>;
    map_n(
        n, y, [](B v) { return xsimd::select(v < B(T(0)), B(T(0)), v); }, [](T v) { return v < T(0) ? T(0) : v; }, x);
}

template <class T>
void relu_backward(const T* x, const T* dy, T* dx, std::size_t n)
{
    using B = batch<T>;
    map_n(
        n, dx, [](B v, B g) { return xsimd::select(v <= B(T(0)), B(T(0)), g); },
        [](T v, T g) { return v <= T(0) ? T(0) : g; }, x, dy);
}

// erf on float lanes: the rational minimax fit Eigen and XLA use (odd degree-13 over even degree-8
// on [-4, 4], where float erf is +-1 beyond), |error| < 4e-7, about 1.6x xsimd::erf, which branches
// over ranges. Other types keep xsimd::erf.
template <class T>
PARALLAX_INLINE batch<T> erf_lanes(batch<T> x)
{
    if constexpr (std::is_same_v<T, float>) {
        using B = batch<float>;
        x = xsimd::max(xsimd::min(x, B(4.f)), B(-4.f));
        const B x2 = x * x;
        B p = xsimd::fma(x2, B(-2.72614225801306e-10f), B(2.77068142495902e-08f));
        p = xsimd::fma(x2, p, B(-2.10102402082508e-06f));
        p = xsimd::fma(x2, p, B(-5.69250639462346e-05f));
        p = xsimd::fma(x2, p, B(-7.34990630326855e-04f));
        p = xsimd::fma(x2, p, B(-2.95459980854025e-03f));
        p = xsimd::fma(x2, p, B(-1.60960333262415e-02f));
        B q = xsimd::fma(x2, B(-1.45660718464996e-05f), B(-2.13374055278905e-04f));
        q = xsimd::fma(x2, q, B(-1.68282697438203e-03f));
        q = xsimd::fma(x2, q, B(-7.37332916720468e-03f));
        q = xsimd::fma(x2, q, B(-1.42647390514189e-02f));
        return x * p / q;
    } else {
        return xsimd::erf(x);
    }
}

template <class T>
void gelu_forward(const T* x, T* y, std::size_t n)
{
    using B = batch<T>;
    const T inv_sqrt2 = T(0.70710678118654752440);
    map_n(
        n, y, [&](B v) { return B(T(0.5)) * v * (B(T(1)) + erf_lanes(v * B(inv_sqrt2))); },
        [&](T v) { return T(0.5) * v * (T(1) + std::erf(v * inv_sqrt2)); }, x);
}

template <class T>
void gelu_backward(const T* x, const T* dy, T* dx, std::size_t n)
{
    using B = batch<T>;
    const T inv_sqrt2 = T(0.70710678118654752440);
    const T inv_sqrt_2pi = T(0.39894228040143267794);
    map_n(
        n, dx,
        [&](B v, B g) {
            const B cdf = B(T(0.5)) * (B(T(1)) + erf_lanes(v * B(inv_sqrt2)));
            const B pdf = xsimd::exp(B(T(-0.5)) * v * v) * B(inv_sqrt_2pi);
            return g * (cdf + v * pdf);
        },
        [&](T v, T g) {
            const T cdf = T(0.5) * (T(1) + std::erf(v * inv_sqrt2));
            const T pdf = std::exp(T(-0.5) * v * v) * inv_sqrt_2pi;
            return g * (cdf + v * pdf);
        },
        x, dy);
}

// One pass for both (the Swin MLP's backward, which recomputes GELU's output instead of keeping it):
// the lanes compute what gelu_forward and gelu_backward compute, so the bits are theirs.
template <class T>
void gelu_forward_backward(const T* x, const T* dy, T* y, T* dx, std::size_t n)
{
    using B = batch<T>;
    const T inv_sqrt2 = T(0.70710678118654752440);
    const T inv_sqrt_2pi = T(0.39894228040143267794);
    constexpr std::size_t w = B::size;
    const std::size_t nv = n - n % w;
    std::size_t i = 0;
    for (; i < nv; i += w) {
        const B v = B::load_unaligned(x + i), g = B::load_unaligned(dy + i);
        const B erf = erf_lanes(v * B(inv_sqrt2));
        (B(T(0.5)) * v * (B(T(1)) + erf)).store_unaligned(y + i);
        const B cdf = B(T(0.5)) * (B(T(1)) + erf);
        const B pdf = xsimd::exp(B(T(-0.5)) * v * v) * B(inv_sqrt_2pi);
        (g * (cdf + v * pdf)).store_unaligned(dx + i);
    }
    for (; i < n; ++i) {
        const T e = std::erf(x[i] * inv_sqrt2);
        y[i] = T(0.5) * x[i] * (T(1) + e);
        const T cdf = T(0.5) * (T(1) + e);
        const T pdf = std::exp(T(-0.5) * x[i] * x[i]) * inv_sqrt_2pi;
        dx[i] = dy[i] * (cdf + x[i] * pdf);
    }
}

template <class T>
void tanh_forward(const T* x, T* y, std::size_t n)
{
    using B = batch<T>;
    map_n(n, y, [](B v) { return xsimd::tanh(v); }, [](T v) { return std::tanh(v); }, x);
}

template <class T>
void tanh_backward(const T* y, const T* dy, T* dx, std::size_t n)
{
    using B = batch<T>;
    map_n(
        n, dx, [](B v, B g) { return g * (B(T(1)) - v * v); }, [](T v, T g) { return g * (T(1) - v * v); }, y, dy);
}

template <class T>
void sigmoid_forward(const T* x, T* y, std::size_t n)
{
    using B = batch<T>;
    map_n(
        n, y, [](B v) { return B(T(1)) / (B(T(1)) + xsimd::exp(-v)); },
        [](T v) { return T(1) / (T(1) + std::exp(-v)); }, x);
}

template <class T>
void sigmoid_backward(const T* y, const T* dy, T* dx, std::size_t n)
{
    using B = batch<T>;
    map_n(
        n, dx, [](B v, B g) { return g * v * (B(T(1)) - v); }, [](T v, T g) { return g * v * (T(1) - v); }, y, dy);
}

template <class T>
void axpy(T a, const T* x, T* y, std::size_t n)
{
    using B = batch<T>;
    map_n(
        n, y, [a](B u, B v) { return v + B(a) * u; }, [a](T u, T v) { return v + a * u; }, x,
        static_cast<const T*>(y));
}

template <class T>
void scale(T a, const T* x, T* y, std::size_t n)
{
    using B = batch<T>;
    map_n(n, y, [a](B u) { return B(a) * u; }, [a](T u) { return a * u; }, x);
}

template <class T>
void add(const T* a, const T* b, T* y, std::size_t n)
{
    using B = batch<T>;
    map_n(n, y, [](B u, B v) { return u + v; }, [](T u, T v) { return u + v; }, a, b);
}

template <class T>
void mul(const T* a, const T* b, T* y, std::size_t n)
{
    using B = batch<T>;
    map_n(n, y, [](B u, B v) { return u * v; }, [](T u, T v) { return u * v; }, a, b);
}

template <class T>
void mul_add(const T* x, const T* s, const T* t, T* y, std::size_t n)
{
    using B = batch<T>;
    map_n(n, y, [](B u, B v, B c) { return u * v + c; }, [](T u, T v, T c) { return u * v + c; }, x, s, t);
}

template <class T>
RowStats<T> layer_norm_row_forward(const T* x, const T* w, const T* b, T* y, std::size_t n, T eps)
{
    using B = batch<T>;
    constexpr std::size_t w_ = B::size;
    const std::size_t nv = n - n % w_;
    const T mean = sum(x, n) / T(n);
    B acc(T(0));
    std::size_t i = 0;
    for (; i < nv; i += w_) {
        const B d = B::load_unaligned(x + i) - B(mean);
        acc += d * d;
    }
    T var = xsimd::hadd(acc);
    for (; i < n; ++i) var += (x[i] - mean) * (x[i] - mean);
    var /= T(n);
    const T rstd = T(1) / std::sqrt(var + eps);
    map_n(
        n, y, [&](B u, B g, B c) { return (u - B(mean)) * B(rstd) * g + c; },
        [&](T u, T g, T c) { return (u - mean) * rstd * g + c; }, x, w, b);
    return {mean, rstd};
}

template <class T>
void layer_norm_row_backward(const T* x, const T* dy, const T* w, RowStats<T> st, T* dx, T* dw, T* db, std::size_t n)
{
    using B = batch<T>;
    constexpr std::size_t w_ = B::size;
    const std::size_t nv = n - n % w_;
    const B mean(st.mean), rstd(st.rstd);
    B acc_g(T(0)), acc_gx(T(0));
    std::size_t i = 0;
    for (; i < nv; i += w_) {
        const B xhat = (B::load_unaligned(x + i) - mean) * rstd;
        const B g = B::load_unaligned(dy + i);
        const B gw = g * B::load_unaligned(w + i);
        acc_g += gw;
        acc_gx += gw * xhat;
        (B::load_unaligned(dw + i) + g * xhat).store_unaligned(dw + i);
        (B::load_unaligned(db + i) + g).store_unaligned(db + i);
    }
    T mean_g = xsimd::hadd(acc_g), mean_gx = xsimd::hadd(acc_gx);
    for (; i < n; ++i) {
        const T xhat = (x[i] - st.mean) * st.rstd;
        const T gw = dy[i] * w[i];
        mean_g += gw;
        mean_gx += gw * xhat;
        dw[i] += dy[i] * xhat;
        db[i] += dy[i];
    }
    mean_g /= T(n);
    mean_gx /= T(n);
    const B mg(mean_g), mgx(mean_gx);
    map_n(
        n, dx,
        [&](B u, B g, B ww) { return rstd * (g * ww - mg - (u - mean) * rstd * mgx); },
        [&](T u, T g, T ww) { return st.rstd * (g * ww - mean_g - (u - st.mean) * st.rstd * mean_gx); }, x, dy, w);
}

}  // namespace fast
PARALLAX_XSIMD_WARNINGS_ON
#else
template <class T>
inline constexpr bool has_simd = false;
namespace fast = ::parallax::kernels::reference;  // never called: keeps the dispatch below free of #if
#endif

}  // namespace detail

// Whether kernels::f uses xsimd for T on this target (benches and tests print it).
template <class T>
inline constexpr bool uses_simd = detail::has_simd<T>;

template <class T>
void relu_forward(const T* x, T* y, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::relu_forward(x, y, n);
    else reference::relu_forward(x, y, n);
}

template <class T>
void relu_backward(const T* x, const T* dy, T* dx, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::relu_backward(x, dy, dx, n);
    else reference::relu_backward(x, dy, dx, n);
}

template <class T>
void gelu_forward(const T* x, T* y, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::gelu_forward(x, y, n);
    else reference::gelu_forward(x, y, n);
}

template <class T>
void gelu_backward(const T* x, const T* dy, T* dx, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::gelu_backward(x, dy, dx, n);
    else reference::gelu_backward(x, dy, dx, n);
}

template <class T>
void gelu_forward_backward(const T* x, const T* dy, T* y, T* dx, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::gelu_forward_backward(x, dy, y, dx, n);
    else reference::gelu_forward_backward(x, dy, y, dx, n);
}

template <class T>
void tanh_forward(const T* x, T* y, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::tanh_forward(x, y, n);
    else reference::tanh_forward(x, y, n);
}

template <class T>
void tanh_backward(const T* y, const T* dy, T* dx, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::tanh_backward(y, dy, dx, n);
    else reference::tanh_backward(y, dy, dx, n);
}

template <class T>
void sigmoid_forward(const T* x, T* y, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::sigmoid_forward(x, y, n);
    else reference::sigmoid_forward(x, y, n);
}

template <class T>
void sigmoid_backward(const T* y, const T* dy, T* dx, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::sigmoid_backward(y, dy, dx, n);
    else reference::sigmoid_backward(y, dy, dx, n);
}

template <class T>
void axpy(T a, const T* x, T* y, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::axpy(a, x, y, n);
    else reference::axpy(a, x, y, n);
}

template <class T>
void scale(T a, const T* x, T* y, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::scale(a, x, y, n);
    else reference::scale(a, x, y, n);
}

template <class T>
void add(const T* a, const T* b, T* y, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::add(a, b, y, n);
    else reference::add(a, b, y, n);
}

template <class T>
void mul(const T* a, const T* b, T* y, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::mul(a, b, y, n);
    else reference::mul(a, b, y, n);
}

template <class T>
void mul_add(const T* x, const T* s, const T* t, T* y, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::mul_add(x, s, t, y, n);
    else reference::mul_add(x, s, t, y, n);
}

template <class T>
void argmax_step(const T* x, std::uint32_t index, T* best, std::uint32_t* arg, std::size_t n)
{
    if constexpr (detail::has_simd<T> && std::is_same_v<T, float>) detail::fast::argmax_step(x, index, best, arg, n);
    else reference::argmax_step(x, index, best, arg, n);
}

template <class T>
T sum(const T* x, std::size_t n)
{
    if constexpr (detail::has_simd<T>) return detail::fast::sum(x, n);
    else return reference::sum(x, n);
}

template <class T>
RowStats<T> layer_norm_row_forward(const T* x, const T* w, const T* b, T* y, std::size_t n, T eps)
{
    if constexpr (detail::has_simd<T>) return detail::fast::layer_norm_row_forward(x, w, b, y, n, eps);
    else return reference::layer_norm_row_forward(x, w, b, y, n, eps);
}

template <class T>
void layer_norm_row_backward(const T* x, const T* dy, const T* w, RowStats<T> st, T* dx, T* dw, T* db, std::size_t n)
{
    if constexpr (detail::has_simd<T>) detail::fast::layer_norm_row_backward(x, dy, w, st, dx, dw, db, n);
    else reference::layer_norm_row_backward(x, dy, w, st, dx, dw, db, n);
}

}  // namespace parallax::kernels
