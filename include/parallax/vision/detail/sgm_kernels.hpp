// parallax/vision/detail/sgm_kernels.hpp: the inner loops of semi-global matching, each beside its
// scalar reference (implementation detail of vision/sgm.hpp).
//
// One path step (Hirschmueller 2008, eq. 13) over the D disparities of one pixel:
//   L(p, d) = C(p, d) + min(L(q, d), L(q, d-1) + P1, L(q, d+1) + P1, min_k L(q, k) + P2) - min_k L(q, k)
// with q the previous pixel on the path. L arrays are padded: l[-1] = l[D] = 0xFFFF, so the d-1 and
// d+1 neighbours need no branch. Costs are uint16 and sums saturate.
#pragma once

#include "parallax/config.hpp"

#include "parallax/core/detail/simd_include.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

#if defined(__SSE4_1__)
#include <immintrin.h>
#endif

namespace parallax::vision::detail {

inline constexpr std::uint16_t sgm_inf = 0xFFFF;

inline std::uint16_t sat_add_u16(std::uint32_t a, std::uint32_t b) noexcept
{
    return static_cast<std::uint16_t>(std::min<std::uint32_t>(a + b, 0xFFFF));
}

// Scalar reference. Returns min_d of the new L. Accumulate: s += L (saturating), else s = L.
template <bool Accumulate>
inline std::uint16_t sgm_step_scalar(const std::uint16_t* lp, std::uint16_t minp, const std::uint16_t* c, std::uint16_t* lc,
                                     std::uint16_t* s, std::size_t d_count, std::uint16_t p1, std::uint16_t p2) noexcept
{
    const std::uint16_t jump = sat_add_u16(minp, p2);
    std::uint16_t mn = sgm_inf;
    for (std::size_t d = 0; d < d_count; ++d) {
        const std::uint16_t m = std::min({lp[d], sat_add_u16(lp[std::ptrdiff_t(d) - 1], p1), sat_add_u16(lp[d + 1], p1), jump});
        const auto v = static_cast<std::uint16_t>(c[d] + (m - minp));
        lc[d] = v;
        mn = std::min(mn, v);
        s[d] = Accumulate ? sat_add_u16(s[d], v) : v;
    }
    return mn;
}

// xsimd 8.1's AVX-512BW saturating add and select do not compile under GCC without optimisation
// (its intrinsics are casting macros there), so that configuration takes the scalar loops.
#if !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE) && !(defined(__GNUC__) && !defined(__clang__) && !defined(__OPTIMIZE__) && defined(__AVX512BW__))
inline constexpr bool sgm_has_simd = true;
using sgm_batch = xsimd::batch<std::uint16_t, xsimd::default_arch>;

// Horizontal minimum; phminposuw where SSE4.1 exists (one instruction for 8 lanes), else a store.
template <class B>  // a template, so the branches for other register widths are discarded
inline std::uint16_t hmin(const B& v) noexcept
{
#if defined(__AVX512BW__)
    if constexpr (sizeof(B) == 64) {
        const __m512i z = v;
        // maskz forms: GCC 12's plain cast/extract trip -Wmaybe-uninitialized on their undefined upper half.
        const __m256i y = _mm256_min_epu16(_mm512_maskz_extracti64x4_epi64(0xFF, z, 0), _mm512_maskz_extracti64x4_epi64(0xFF, z, 1));
        return static_cast<std::uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(_mm_min_epu16(_mm256_castsi256_si128(y), _mm256_extracti128_si256(y, 1)))));
    }
#endif
#if defined(__AVX2__)
    if constexpr (sizeof(B) == 32) {
        const __m256i y = v;
        return static_cast<std::uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(_mm_min_epu16(_mm256_castsi256_si128(y), _mm256_extracti128_si256(y, 1)))));
    }
#endif
#if defined(__SSE4_1__)
    if constexpr (sizeof(B) == 16) {
        const __m128i x = v;
        return static_cast<std::uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(x)));
    }
#endif
    alignas(64) std::uint16_t t[B::size];
    v.store_aligned(t);
    return *std::min_element(t, t + B::size);
}

// Bit i set where lane i of a uint16 comparison holds: a k-register on AVX-512, movemask (two bits per
// lane, squeezed to one) on SSE/AVX2, lane by lane elsewhere.
inline std::uint32_t squeeze_pairs(std::uint32_t m) noexcept  // bits 0, 2, 4, ... -> bits 0, 1, 2, ...
{
    m &= 0x55555555u;
    m = (m | (m >> 1)) & 0x33333333u;
    m = (m | (m >> 2)) & 0x0F0F0F0Fu;
    m = (m | (m >> 4)) & 0x00FF00FFu;
    return (m | (m >> 8)) & 0x0000FFFFu;
}
template <class BB>  // dispatches on the register's size (a k-mask is 4 bytes), like hmin
inline std::uint64_t lane_mask(const BB& m) noexcept
{
#if defined(__AVX512BW__)
    if constexpr (sizeof(BB) == 4 && BB::size == 32) return static_cast<__mmask32>(m);
#endif
#if defined(__AVX2__)
    if constexpr (sizeof(BB) == 32) return squeeze_pairs(static_cast<std::uint32_t>(_mm256_movemask_epi8(m)));
#endif
#if defined(__SSE4_1__)
    if constexpr (sizeof(BB) == 16) return squeeze_pairs(static_cast<std::uint32_t>(_mm_movemask_epi8(m)));
#endif
    bool t[BB::size];
    m.store_unaligned(t);
    std::uint64_t bits = 0;
    for (std::size_t i = 0; i < BB::size; ++i) bits |= std::uint64_t(t[i]) << i;
    return bits;
}

template <bool Accumulate>
inline std::uint16_t sgm_step_simd(const std::uint16_t* lp, std::uint16_t minp, const std::uint16_t* c, std::uint16_t* lc,
                                   std::uint16_t* s, std::size_t d_count, std::uint16_t p1, std::uint16_t p2) noexcept
{
    using B = sgm_batch;
    const B vp1(p1), vjump(sat_add_u16(minp, p2)), vminp(minp);
    B vmin(sgm_inf);
    std::size_t d = 0;
    for (; d + B::size <= d_count; d += B::size) {
        const B a = B::load_unaligned(lp + d);
        const B l = xsimd::sadd(B::load_unaligned(lp + d - 1), vp1);
        const B r = xsimd::sadd(B::load_unaligned(lp + d + 1), vp1);
        const B m = xsimd::min(xsimd::min(a, vjump), xsimd::min(l, r));
        const B v = B::load_unaligned(c + d) + (m - vminp);
        v.store_unaligned(lc + d);
        vmin = xsimd::min(vmin, v);
        if constexpr (Accumulate) xsimd::sadd(B::load_unaligned(s + d), v).store_unaligned(s + d);
        else v.store_unaligned(s + d);
    }
    std::uint16_t mn = hmin(vmin);
    if (d < d_count) mn = std::min(mn, sgm_step_scalar<Accumulate>(lp + d, minp, c + d, lc + d, s + d, d_count - d, p1, p2));
    return mn;
}
#endif

// Winner-takes-all of one pixel: the first d of least cost, and whether it is unique (no cost
// outside d-1..d+1 within the uniqueness margin, OpenCV's rule S[d] (100 - u) < S_min 100).
struct SgmWinner {
    std::size_t d;
    std::uint16_t cost;
    bool unique;
};
inline SgmWinner sgm_winner_scalar(const std::uint16_t* sp, std::size_t d_count, int uniqueness) noexcept
{
    std::size_t best = 0;
    for (std::size_t d = 1; d < d_count; ++d)
        if (sp[d] < sp[best]) best = d;
    const std::uint32_t mn = sp[best];
    bool unique = true;
    if (uniqueness > 0)
        for (std::size_t d = 0; d < d_count && unique; ++d)
            if ((d + 1 < best || d > best + 1) && std::uint32_t(sp[d]) * std::uint32_t(100 - uniqueness) < mn * 100u) unique = false;
    return {best, sp[best], unique};
}

// Right-view winners from the same volume: right pixel xr = x - d sees cost sp[d]. The arrays are
// stored reversed (index W-1-xr) so that d = 0..n-1 of pixel x touches consecutive entries from
// `rev`; ties keep the earlier (smaller) x, as the scalar loop does.
inline void sgm_track_right_scalar(const std::uint16_t* sp, std::size_t n, std::uint16_t* rev_cost, std::uint16_t* rev_d) noexcept
{
    for (std::size_t d = 0; d < n; ++d)
        if (sp[d] < rev_cost[d]) rev_cost[d] = sp[d], rev_d[d] = std::uint16_t(d);
}

#if !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE) && !(defined(__GNUC__) && !defined(__clang__) && !defined(__OPTIMIZE__) && defined(__AVX512BW__))
inline SgmWinner sgm_winner_simd(const std::uint16_t* sp, std::size_t d_count, int uniqueness) noexcept
{
    using B = sgm_batch;
    if (d_count < B::size) return sgm_winner_scalar(sp, d_count, uniqueness);
    B vmin(sgm_inf);
    std::size_t d = 0;
    for (; d + B::size <= d_count; d += B::size) vmin = xsimd::min(vmin, B::load_unaligned(sp + d));
    std::uint16_t mn = hmin(vmin);
    for (std::size_t e = d; e < d_count; ++e) mn = std::min(mn, sp[e]);
    std::size_t best = d_count;
    {
        const B target(mn);
        for (std::size_t c = 0; c + B::size <= d_count; c += B::size)
            if (const std::uint64_t m = lane_mask(B::load_unaligned(sp + c) == target)) {
                best = c + std::size_t(std::countr_zero(m));
                break;
            }
        if (best == d_count)  // in the tail past the last full register
            for (best = d; sp[best] != mn;) ++best;
    }
    bool unique = true;
    if (uniqueness > 0) {
        // Costs strictly below ceil(mn 100 / (100 - u)) break uniqueness, except the winner's and its
        // neighbours': a lane mask per register, with the winner's three lanes cleared.
        const std::uint32_t thr = (std::uint32_t(mn) * 100u + std::uint32_t(100 - uniqueness) - 1) / std::uint32_t(100 - uniqueness);
        if (thr > sgm_inf) return {best, mn, sgm_winner_scalar(sp, d_count, uniqueness).unique};  // no uint16 threshold
        const B vthr(static_cast<std::uint16_t>(thr));
        const std::size_t lo = best > 0 ? best - 1 : 0, hi = best + 2;  // [lo, hi) may break nothing
        std::size_t e = 0;
        for (; e + B::size <= d_count && unique; e += B::size) {
            std::uint64_t m = lane_mask(B::load_unaligned(sp + e) < vthr);
            for (std::size_t k = std::max(lo, e); k < std::min(hi, e + B::size); ++k) m &= ~(std::uint64_t(1) << (k - e));
            unique = m == 0;
        }
        for (; e < d_count && unique; ++e) unique = (e >= lo && e < hi) || sp[e] >= thr;
    }
    return {best, mn, unique};
}

inline void sgm_track_right_simd(const std::uint16_t* sp, std::size_t n, std::uint16_t* rev_cost, std::uint16_t* rev_d) noexcept
{
    using B = sgm_batch;
    alignas(64) static constexpr auto iota = [] {
        std::array<std::uint16_t, 64> a{};
        for (std::size_t i = 0; i < 64; ++i) a[i] = std::uint16_t(i);
        return a;
    }();
    static_assert(B::size <= 64, "parallax::vision: SIMD registers wider than 64 lanes of uint16 are not expected");
    std::size_t d = 0;
    B lanes = B::load_aligned(iota.data());
    const B step(static_cast<std::uint16_t>(B::size));
    for (; d + B::size <= n; d += B::size, lanes += step) {
        const B v = B::load_unaligned(sp + d), c = B::load_unaligned(rev_cost + d);
        const auto lt = v < c;
        xsimd::min(v, c).store_unaligned(rev_cost + d);
        xsimd::select(lt, lanes, B::load_unaligned(rev_d + d)).store_unaligned(rev_d + d);
    }
    for (; d < n; ++d)
        if (sp[d] < rev_cost[d]) rev_cost[d] = sp[d], rev_d[d] = std::uint16_t(d);
}
#else
// Without a usable instruction set the "vector" kernels are the references, so callers need no #if.
inline constexpr bool sgm_has_simd = false;
template <bool Accumulate>
inline std::uint16_t sgm_step_simd(const std::uint16_t* lp, std::uint16_t minp, const std::uint16_t* c, std::uint16_t* lc,
                                   std::uint16_t* s, std::size_t d_count, std::uint16_t p1, std::uint16_t p2) noexcept
{
    return sgm_step_scalar<Accumulate>(lp, minp, c, lc, s, d_count, p1, p2);
}
inline SgmWinner sgm_winner_simd(const std::uint16_t* sp, std::size_t d_count, int uniqueness) noexcept
{
    return sgm_winner_scalar(sp, d_count, uniqueness);
}
inline void sgm_track_right_simd(const std::uint16_t* sp, std::size_t n, std::uint16_t* rev_cost, std::uint16_t* rev_d) noexcept
{
    sgm_track_right_scalar(sp, n, rev_cost, rev_d);
}
#endif

// The kernel the matcher uses: the vector one where xsimd has an instruction set, else the reference.
template <bool Accumulate>
inline std::uint16_t sgm_step(const std::uint16_t* lp, std::uint16_t minp, const std::uint16_t* c, std::uint16_t* lc,
                              std::uint16_t* s, std::size_t d_count, std::uint16_t p1, std::uint16_t p2) noexcept
{
    return sgm_step_simd<Accumulate>(lp, minp, c, lc, s, d_count, p1, p2);
}

// First pixel of a path: L = C.
template <bool Accumulate>
inline std::uint16_t sgm_start(const std::uint16_t* c, std::uint16_t* lc, std::uint16_t* s, std::size_t d_count) noexcept
{
    std::uint16_t mn = sgm_inf;
    for (std::size_t d = 0; d < d_count; ++d) {
        lc[d] = c[d];
        mn = std::min(mn, c[d]);
        s[d] = Accumulate ? sat_add_u16(s[d], c[d]) : c[d];
    }
    return mn;
}

// Census transform over a (2*rx+1) x (2*ry+1) window, centre excluded (at most 64 bits): bit set where
// the neighbour is darker than the centre, the first neighbour (row-major) in the highest bit. Borders
// replicate the edge pixel. One row y into out[0, W). The bits are gathered eight neighbours at a time
// in bytes (64 pixels per AVX-512 compare) and shifted into the codes once per byte, not once per bit.
// `scratch` is the caller's (kept between rows, so a row allocates nothing).
inline void census_row(const std::uint8_t* img, std::size_t width, std::size_t height, std::size_t stride, int rx, int ry, std::size_t y,
                       std::uint64_t* out, std::vector<std::uint8_t>& scratch)
{
    const auto w = std::ptrdiff_t(width), h = std::ptrdiff_t(height);
    const std::size_t pw = std::size_t(w + 2 * rx), rows = std::size_t(2 * ry + 1);
    scratch.resize(rows * pw + width);
    for (int dy = -ry; dy <= ry; ++dy) {
        const std::ptrdiff_t yy = std::clamp<std::ptrdiff_t>(std::ptrdiff_t(y) + dy, 0, h - 1);
        const std::uint8_t* src = img + std::size_t(yy) * stride;
        std::uint8_t* dst = scratch.data() + std::size_t(dy + ry) * pw;
        std::memcpy(dst + rx, src, width);
        std::fill(dst, dst + rx, src[0]);
        std::fill(dst + rx + w, dst + 2 * rx + w, src[w - 1]);
    }
    std::uint8_t* acc = scratch.data() + rows * pw;
    const std::uint8_t* centre = img + y * stride;
    std::fill(out, out + width, 0);
    std::fill(acc, acc + width, 0);
    int bits = 0;
    for (int dy = -ry; dy <= ry; ++dy)
        for (int dx = -rx; dx <= rx; ++dx) {
            if (dx == 0 && dy == 0) continue;
            const std::uint8_t* nb = scratch.data() + std::size_t(dy + ry) * pw + std::size_t(rx + dx);
            for (std::size_t x = 0; x < width; ++x) acc[x] = static_cast<std::uint8_t>((acc[x] << 1) | (nb[x] < centre[x]));
            if (++bits == 8) {
                for (std::size_t x = 0; x < width; ++x) out[x] = (out[x] << 8) | acc[x], acc[x] = 0;
                bits = 0;
            }
        }
    if (bits)
        for (std::size_t x = 0; x < width; ++x) out[x] = (out[x] << bits) | acc[x];
}
// Census costs of one row: c[x D + d] = popcount(left[x] ^ right[x - dmin - d]), right pixels left of
// the image replaced by its first one. `rev` is scratch: the right row reversed and padded on the far
// side, so the candidates of pixel x are rev[W - 1 - x + dmin + d], contiguous in d (a loop compilers
// vectorise, with vpopcntq where AVX-512 VPOPCNTDQ exists).
inline void census_cost_row(const std::uint64_t* cl, const std::uint64_t* cr, std::size_t width, std::size_t dmin, std::size_t d_count,
                            std::uint16_t* c, std::vector<std::uint64_t>& rev)
{
    rev.resize(width + dmin + d_count);
    for (std::size_t i = 0; i < rev.size(); ++i) rev[i] = cr[i < width ? width - 1 - i : 0];
    for (std::size_t x = 0; x < width; ++x) {
        const std::uint64_t v = cl[x];
        const std::uint64_t* r = rev.data() + (width - 1 - x + dmin);
        std::uint16_t* cx = c + x * d_count;
        for (std::size_t d = 0; d < d_count; ++d) cx[d] = std::uint16_t(std::popcount(v ^ r[d]));
    }
}

// Birchfield-Tomasi sampling-insensitive dissimilarity of left pixel x and right pixel x - d, from
// the half-pixel interpolants of both rows (symmetric form). Rows are 8-bit.
struct BtRange {
    std::uint8_t lo, hi;
};
inline void bt_ranges(const std::uint8_t* row, std::size_t width, BtRange* out)
{
    for (std::size_t x = 0; x < width; ++x) {
        const int v = row[x];
        const int a = x > 0 ? (v + row[x - 1]) / 2 : v;
        const int b = x + 1 < width ? (v + row[x + 1]) / 2 : v;
        out[x] = {std::uint8_t(std::min({v, a, b})), std::uint8_t(std::max({v, a, b}))};
    }
}
inline std::uint16_t bt_cost(std::uint8_t il, BtRange rl, std::uint8_t ir, BtRange rr) noexcept
{
    const int dl = std::max({0, int(il) - int(rr.hi), int(rr.lo) - int(il)});
    const int dr = std::max({0, int(ir) - int(rl.hi), int(rl.lo) - int(ir)});
    return std::uint16_t(std::min(dl, dr));
}

// Per-pixel BT costs of one row: c[x D + d] = bt_cost(left x, right max(x - dmin - d, 0)), as
// matching columns of the right image off its left edge the first one (census_cost_row does the
// same). The scratch holds both rows' ranges, and the right row's values and ranges laid out reversed
// (index W-1-xr) and padded on the far side with pixel 0's, so that pixel x's candidates are
// contiguous in d: one vector load per register of candidates, no gather.
struct BtRowScratch {
    std::vector<BtRange> rl, rr;             // (W) ranges of the left and right rows
    std::vector<std::uint16_t> v, lo, hi;    // (W + dmin + D) the right row's values and ranges, reversed
};
inline void bt_prepare_row(const std::uint8_t* il, const std::uint8_t* ir, std::size_t width, std::size_t dmin, std::size_t d_count,
                           BtRowScratch& sc)
{
    sc.rl.resize(width), sc.rr.resize(width);
    bt_ranges(il, width, sc.rl.data());
    bt_ranges(ir, width, sc.rr.data());
    const std::size_t n = width + dmin + d_count;
    sc.v.resize(n), sc.lo.resize(n), sc.hi.resize(n);
    for (std::size_t j = 0; j < n; ++j) {
        const std::size_t xr = j < width ? width - 1 - j : 0;
        sc.v[j] = ir[xr], sc.lo[j] = sc.rr[xr].lo, sc.hi[j] = sc.rr[xr].hi;
    }
}
// bt_cost of left pixel x and the candidate at j of bt_prepare_row's reversed right row (the values
// there are the 8-bit pixels and ranges, widened).
inline std::uint16_t bt_cost_prepared(std::uint8_t il, BtRange rl, const BtRowScratch& sc, std::size_t j) noexcept
{
    return bt_cost(il, rl, std::uint8_t(sc.v[j]), BtRange{std::uint8_t(sc.lo[j]), std::uint8_t(sc.hi[j])});
}
// Scalar reference: the definition, pixel by pixel.
inline void bt_cost_row_scalar(const std::uint8_t* il, const std::uint8_t* ir, std::size_t width, std::size_t dmin, std::size_t d_count,
                               std::uint16_t* c, BtRowScratch& sc)
{
    sc.rl.resize(width), sc.rr.resize(width);
    bt_ranges(il, width, sc.rl.data());
    bt_ranges(ir, width, sc.rr.data());
    for (std::size_t x = 0; x < width; ++x)
        for (std::size_t d = 0; d < d_count; ++d) {
            const auto xr = std::size_t(std::max<std::ptrdiff_t>(std::ptrdiff_t(x) - std::ptrdiff_t(dmin + d), 0));
            c[x * d_count + d] = bt_cost(il[x], sc.rl[x], ir[xr], sc.rr[xr]);
        }
}
// out[i] = min(sum_k rows[k][i], cap), saturating: the box sums of the BT cost, horizontal (rows =
// the costs of columns x-r..x+r, n = D) and vertical (rows = the horizontal sums of rows y-r..y+r).
// From `first` on only, so the vector kernel's tail is this loop.
inline void sum_rows_scalar(const std::uint16_t* const* rows, std::size_t count, std::uint16_t* out, std::size_t n, std::uint16_t cap,
                            std::size_t first = 0) noexcept
{
    for (std::size_t i = first; i < n; ++i) {
        std::uint32_t acc = 0;
        for (std::size_t k = 0; k < count; ++k) acc += rows[k][i];
        out[i] = static_cast<std::uint16_t>(std::min<std::uint32_t>(acc, cap));
    }
}

#if !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE) && !(defined(__GNUC__) && !defined(__clang__) && !defined(__OPTIMIZE__) && defined(__AVX512BW__))
// The same costs from bt_prepare_row's layout, a register of candidates at a time: max(0, a - b)
// is a saturating subtraction, so the cost is exact in uint16 lanes.
inline void bt_cost_row_simd(const std::uint8_t* il, std::size_t width, std::size_t dmin, std::size_t d_count, std::uint16_t* c,
                             const BtRowScratch& sc) noexcept
{
    using B = sgm_batch;
    for (std::size_t x = 0; x < width; ++x) {
        const std::size_t at = width - 1 - x + dmin;
        const std::uint16_t* v = sc.v.data() + at;
        const std::uint16_t* lo = sc.lo.data() + at;
        const std::uint16_t* hi = sc.hi.data() + at;
        std::uint16_t* cx = c + x * d_count;
        const B u(il[x]), u0(sc.rl[x].lo), u1(sc.rl[x].hi);
        std::size_t d = 0;
        for (; d + B::size <= d_count; d += B::size) {
            const B vv = B::load_unaligned(v + d);
            const B dl = xsimd::max(xsimd::ssub(u, B::load_unaligned(hi + d)), xsimd::ssub(B::load_unaligned(lo + d), u));
            const B dr = xsimd::max(xsimd::ssub(vv, u1), xsimd::ssub(u0, vv));
            xsimd::min(dl, dr).store_unaligned(cx + d);
        }
        for (; d < d_count; ++d) cx[d] = bt_cost_prepared(il[x], sc.rl[x], sc, at + d);
    }
}
inline void sum_rows_simd(const std::uint16_t* const* rows, std::size_t count, std::uint16_t* out, std::size_t n, std::uint16_t cap) noexcept
{
    using B = sgm_batch;
    const B vcap(cap);
    std::size_t i = 0;
    // Saturating adds of non-negative terms give min(sum, 0xFFFF), so the cap is exact.
    if (count == 3) {  // the default 3x3 block: no loop over the rows to carry
        const std::uint16_t *a = rows[0], *b = rows[1], *c = rows[2];
        for (; i + B::size <= n; i += B::size)
            xsimd::min(xsimd::sadd(xsimd::sadd(B::load_unaligned(a + i), B::load_unaligned(b + i)), B::load_unaligned(c + i)), vcap).store_unaligned(out + i);
    }
    for (; i + B::size <= n; i += B::size) {
        B acc = B::load_unaligned(rows[0] + i);
        for (std::size_t k = 1; k < count; ++k) acc = xsimd::sadd(acc, B::load_unaligned(rows[k] + i));
        xsimd::min(acc, vcap).store_unaligned(out + i);
    }
    sum_rows_scalar(rows, count, out, n, cap, i);
}
#else
inline void bt_cost_row_simd(const std::uint8_t* il, std::size_t width, std::size_t dmin, std::size_t d_count, std::uint16_t* c,
                             const BtRowScratch& sc) noexcept
{
    for (std::size_t x = 0; x < width; ++x)
        for (std::size_t d = 0; d < d_count; ++d) c[x * d_count + d] = bt_cost_prepared(il[x], sc.rl[x], sc, width - 1 - x + dmin + d);
}
inline void sum_rows_simd(const std::uint16_t* const* rows, std::size_t count, std::uint16_t* out, std::size_t n, std::uint16_t cap) noexcept
{
    sum_rows_scalar(rows, count, out, n, cap);
}
#endif

}  // namespace parallax::vision::detail
