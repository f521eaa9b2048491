// parallax/layers/detail/window_attention_kernels.hpp: one (window, head) tile of WindowAttention (implementation only).
//
// Forward: S = q_s k^T + bias, P = softmax_rows(S), O = P v, with q_s = q d^-1/2 and `bias` holding
// the relative-position bias, the shift mask and -inf on padding (Liu et al. 2021, Eq. 4). Backward:
// dV = P^T dO, dP = dO v^T, dS = P (dP - rowsum(P dP)) (also added to dbias), dQ = dS k (the
// caller scales it by d^-1/2), dK = dS^T q_s. Tiles are row-major and padded (TileLayout): N tokens
// to np columns and D head features to dp, so each row is whole SIMD registers and padding is zero.
// `reference::` holds the scalar loops; `fast::` the xsimd twins (register-blocked tile products,
// vectorised exp), chosen at compile time by `attention_forward` / `attention_backward`.
//   parallax::detail::attention_forward<float, 64, 32>(q, kt, v, bias, p, o);   // layout: TileLayout<float, 64, 32>
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/kernels.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

namespace parallax::detail {

// Elements per SIMD register of the fast path (1: the reference runs).
template <class T>
constexpr std::size_t attention_lanes()
{
#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
    if constexpr (kernels::uses_simd<T>) return kernels::detail::fast::batch<T>::size;
    else
#endif
        return 1;
}

// Padded extents of the tiles for scalar T: rows of np (>= N) and dp (>= D) elements, whole registers.
template <class T, std::size_t N, std::size_t D>
struct TileLayout {
    static constexpr std::size_t lanes = attention_lanes<T>();
    static constexpr std::size_t round_up(std::size_t x, std::size_t m) { return (x + m - 1) / m * m; }
    static constexpr std::size_t np = round_up(N, std::max<std::size_t>(lanes, 4));
    static constexpr std::size_t dp = round_up(D, lanes);
    // Every tile fits in `tile` elements, a whole number of cache lines (so tiles stay 64-byte aligned).
    static constexpr std::size_t tile = round_up(std::max({N * dp, D * np, N * np}), std::max<std::size_t>(1, 64 / sizeof(T)));
};

namespace reference {

// q: (N, dp) scaled, kt: (D, np), v: (N, dp), bias: (N, np) -> p: (N, np), o: (N, dp). Padded outputs are 0.
template <class T, std::size_t N, std::size_t D>
void attention_forward(const T* q, const T* kt, const T* v, const T* bias, T* p, T* o)
{
    using L = TileLayout<T, N, D>;
    for (std::size_t i = 0; i < N; ++i) {
        T* row = p + i * L::np;
        T mx = -std::numeric_limits<T>::infinity();
        for (std::size_t j = 0; j < N; ++j) {
            T s = 0;
            for (std::size_t e = 0; e < D; ++e) s += q[i * L::dp + e] * kt[e * L::np + j];
            row[j] = s + bias[i * L::np + j];
            mx = std::max(mx, row[j]);
        }
        T sum = 0;
        for (std::size_t j = 0; j < N; ++j) sum += (row[j] = std::exp(row[j] - mx));
        for (std::size_t j = 0; j < N; ++j) row[j] /= sum;
        for (std::size_t j = N; j < L::np; ++j) row[j] = T(0);
        for (std::size_t e = 0; e < L::dp; ++e) {
            T acc = 0;
            if (e < D)
                for (std::size_t j = 0; j < N; ++j) acc += row[j] * v[j * L::dp + e];
            o[i * L::dp + e] = acc;
        }
    }
}

// q: (N, dp) scaled, k: (N, dp), vt: (D, np), p: (N, np), dout: (N, dp); ds: (N, np) scratch;
// dbias (N, np) += dS; writes dq (unscaled), dk, dv: (N, dp).
template <class T, std::size_t N, std::size_t D>
void attention_backward(const T* q, const T* k, const T* vt, const T* p, const T* dout, T* ds, T* dbias, T* dq, T* dk, T* dv)
{
    using L = TileLayout<T, N, D>;
    for (std::size_t j = 0; j < N; ++j)
        for (std::size_t e = 0; e < D; ++e) {
            T acc = 0;
            for (std::size_t i = 0; i < N; ++i) acc += p[i * L::np + j] * dout[i * L::dp + e];
            dv[j * L::dp + e] = acc;
        }
    for (std::size_t i = 0; i < N; ++i) {
        T dot = 0;
        for (std::size_t j = 0; j < N; ++j) {
            T g = 0;
            for (std::size_t e = 0; e < D; ++e) g += dout[i * L::dp + e] * vt[e * L::np + j];
            ds[i * L::np + j] = g;
            dot += p[i * L::np + j] * g;
        }
        for (std::size_t j = 0; j < N; ++j) {
            ds[i * L::np + j] = p[i * L::np + j] * (ds[i * L::np + j] - dot);
            dbias[i * L::np + j] += ds[i * L::np + j];
        }
    }
    for (std::size_t i = 0; i < N; ++i)
        for (std::size_t e = 0; e < D; ++e) {
            T a = 0, b = 0;
            for (std::size_t j = 0; j < N; ++j) {
                a += ds[i * L::np + j] * k[j * L::dp + e];
                b += ds[j * L::np + i] * q[j * L::dp + e];
            }
            dq[i * L::dp + e] = a;
            dk[i * L::dp + e] = b;
        }
}

}  // namespace reference

#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
PARALLAX_XSIMD_WARNINGS_OFF
namespace fast {

template <class T>
using batch = kernels::detail::fast::batch<T>;

// R rows x CB registers of C = A B over K: A(r, e) = a[r * SR + e * SE] is broadcast, B's row e
// (b + e * LDB) is loaded, C's row r is c + r * LDC. The accumulators stay in registers.
template <class T, std::size_t R, std::size_t CB, std::size_t K, std::size_t SR, std::size_t SE, std::size_t LDB, std::size_t LDC>
PARALLAX_INLINE void tile_block(const T* a, const T* b, T* c) noexcept
{
    using B = batch<T>;
    constexpr std::size_t w = B::size;
    B acc[R][CB];
    for (std::size_t r = 0; r < R; ++r)
        for (std::size_t j = 0; j < CB; ++j) acc[r][j] = B(T(0));
    for (std::size_t e = 0; e < K; ++e) {
        B bv[CB];
        for (std::size_t j = 0; j < CB; ++j) bv[j] = B::load_unaligned(b + e * LDB + j * w);
        for (std::size_t r = 0; r < R; ++r) {
            const B av(a[r * SR + e * SE]);
            for (std::size_t j = 0; j < CB; ++j) acc[r][j] = xsimd::fma(av, bv[j], acc[r][j]);
        }
    }
    for (std::size_t r = 0; r < R; ++r)
        for (std::size_t j = 0; j < CB; ++j) acc[r][j].store_unaligned(c + r * LDC + j * w);
}

// C (M rows x NV registers) = A (M x K, strided as in tile_block) B (K x NV registers).
template <class T, std::size_t M, std::size_t K, std::size_t NV, std::size_t SR, std::size_t SE, std::size_t LDB, std::size_t LDC>
PARALLAX_INLINE void tile_product(const T* a, const T* b, T* c) noexcept
{
    constexpr std::size_t w = batch<T>::size;
    // AVX-512 and NEON64 have 32 registers, AVX2 and SSE 16: leave room for the B row and a broadcast.
    constexpr std::size_t regs = sizeof(batch<T>) >= 64 ? 24 : 12;
    constexpr std::size_t cb = NV % 4 == 0 ? 4 : NV % 3 == 0 ? 3 : NV % 2 == 0 ? 2 : 1;
    constexpr std::size_t rb = std::max<std::size_t>(1, std::min(M, regs / cb));
    for (std::size_t jv = 0; jv < NV; jv += cb) {
        std::size_t r0 = 0;
        for (; r0 + rb <= M; r0 += rb) tile_block<T, rb, cb, K, SR, SE, LDB, LDC>(a + r0 * SR, b + jv * w, c + r0 * LDC + jv * w);
        if constexpr (M % rb != 0) tile_block<T, M % rb, cb, K, SR, SE, LDB, LDC>(a + r0 * SR, b + jv * w, c + r0 * LDC + jv * w);
    }
}

template <class T>
PARALLAX_INLINE T hmax(const batch<T>& v) noexcept
{
    alignas(64) T lanes[batch<T>::size];
    v.store_aligned(lanes);
    T m = lanes[0];
    for (std::size_t i = 1; i < batch<T>::size; ++i) m = std::max(m, lanes[i]);
    return m;
}

template <class T, std::size_t N, std::size_t D>
void attention_forward(const T* q, const T* kt, const T* v, const T* bias, T* p, T* o)
{
    using L = TileLayout<T, N, D>;
    using B = batch<T>;
    constexpr std::size_t w = B::size, nv = L::np / w;
    tile_product<T, N, D, nv, L::dp, 1, L::np, L::np>(q, kt, p);  // S = q_s k^T
    for (std::size_t i = 0; i < N; ++i) {
        T* row = p + i * L::np;
        const T* brow = bias + i * L::np;
        B s[nv];
        B mx(-std::numeric_limits<T>::infinity());
        for (std::size_t j = 0; j < nv; ++j) {
            s[j] = B::load_unaligned(row + j * w) + B::load_unaligned(brow + j * w);
            mx = xsimd::max(mx, s[j]);
        }
        const B m(hmax(mx));
        B sum(T(0));
        for (std::size_t j = 0; j < nv; ++j) sum += (s[j] = xsimd::exp(s[j] - m));
        const B inv(T(1) / xsimd::hadd(sum));
        for (std::size_t j = 0; j < nv; ++j) (s[j] * inv).store_unaligned(row + j * w);
    }
    tile_product<T, N, N, L::dp / w, L::np, 1, L::dp, L::dp>(p, v, o);  // O = P v
}

template <class T, std::size_t N, std::size_t D>
void attention_backward(const T* q, const T* k, const T* vt, const T* p, const T* dout, T* ds, T* dbias, T* dq, T* dk, T* dv)
{
    using L = TileLayout<T, N, D>;
    using B = batch<T>;
    constexpr std::size_t w = B::size, nv = L::np / w, dv_ = L::dp / w;
    tile_product<T, N, N, dv_, 1, L::np, L::dp, L::dp>(p, dout, dv);  // dV = P^T dO
    tile_product<T, N, D, nv, L::dp, 1, L::np, L::np>(dout, vt, ds);  // dP = dO v^T
    for (std::size_t i = 0; i < N; ++i) {
        const T* prow = p + i * L::np;
        T* grow = ds + i * L::np;
        T* brow = dbias + i * L::np;
        B pv[nv], gv[nv];
        B dot(T(0));
        for (std::size_t j = 0; j < nv; ++j) {
            pv[j] = B::load_unaligned(prow + j * w);
            gv[j] = B::load_unaligned(grow + j * w);
            dot = xsimd::fma(pv[j], gv[j], dot);
        }
        const B d(xsimd::hadd(dot));
        for (std::size_t j = 0; j < nv; ++j) {
            const B g = pv[j] * (gv[j] - d);
            g.store_unaligned(grow + j * w);
            (B::load_unaligned(brow + j * w) + g).store_unaligned(brow + j * w);
        }
    }
    tile_product<T, N, N, dv_, L::np, 1, L::dp, L::dp>(ds, k, dq);  // dQ = dS k
    tile_product<T, N, N, dv_, 1, L::np, L::dp, L::dp>(ds, q, dk);  // dK = dS^T q_s
}

}  // namespace fast
PARALLAX_XSIMD_WARNINGS_ON
#endif

template <class T, std::size_t N, std::size_t D>
void attention_forward(const T* q, const T* kt, const T* v, const T* bias, T* p, T* o)
{
#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
    if constexpr (kernels::uses_simd<T>) fast::attention_forward<T, N, D>(q, kt, v, bias, p, o);
    else
#endif
        reference::attention_forward<T, N, D>(q, kt, v, bias, p, o);
}

template <class T, std::size_t N, std::size_t D>
void attention_backward(const T* q, const T* k, const T* vt, const T* p, const T* dout, T* ds, T* dbias, T* dq, T* dk, T* dv)
{
#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
    if constexpr (kernels::uses_simd<T>) fast::attention_backward<T, N, D>(q, k, vt, p, dout, ds, dbias, dq, dk, dv);
    else
#endif
        reference::attention_backward<T, N, D>(q, k, vt, p, dout, ds, dbias, dq, dk, dv);
}

}  // namespace parallax::detail
