// parallax/core/gemm.hpp: C = alpha * op(A) * op(B) + beta * C on row-major float/double matrices.
//
// The fast path is a packed, cache-blocked GEMM in the BLIS/GotoBLAS shape: op(B) is packed into
// k-major panels NR columns wide (a KC x NB block kept in L2), an xsimd micro-kernel holds an MR x NR
// tile of C in registers (6x64 floats on AVX-512, 6x16 on AVX2, 6x16 on NEON64, 6x8 on SSE2) and
// broadcasts op(A) from its rows (or from an MR x KC packed copy when A is transposed). C is cut into
// M or N stripes across the pool; K never is, so the bits depend on K only, not on the thread count.
// With no xsimd register for T (or PARALLAX_NO_SIMD), Eigen's GEBP runs. `gemm_reference` is the
// naive triple loop the tests and bench check against. A is (M, K) with leading dimension lda, or (K, M) when trans_a.
// Either operand may also be GatheredRows (rows read in place from scattered runs): the convolutions'
// im2col matrices, never copied out.
//   parallax::gemm(parallax::Trans::no, parallax::Trans::yes, M, N, K, 1.f, x, K, w, K, 0.f, y, N, &pool);
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/detail/simd_include.hpp"
#include "parallax/core/thread_pool.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace parallax {

enum class Trans : bool { no = false, yes = true };

// A matrix read in place from scattered rows: row i is K / seg_len runs of seg_len contiguous values,
// run s at base + row_offset[i] + s * seg_stride. A convolution's im2col matrix over a zero-padded
// image is one (a pixel's receptive field is Kernel image rows of Kernel * C values each), so the
// GEMMs below take it without the copy.
template <class T>
struct GatheredRows {
    const T* base;
    const std::size_t* row_offset;
    std::size_t seg_len, seg_stride;
    const T& at(std::size_t i, std::size_t k) const noexcept
    {
        return base[row_offset[i] + k / seg_len * seg_stride + k % seg_len];
    }
    // Rows [0, rows) and columns [0, cols) copied out, row-major: what the gathered GEMM computes with.
    void copy_to(std::size_t rows, std::size_t cols, T* dst) const
    {
        for (std::size_t i = 0; i < rows; ++i)
            for (std::size_t k = 0; k < cols; ++k) dst[i * cols + k] = at(i, k);
    }
};

template <class T>
void gemm_reference(Trans ta, Trans tb, std::size_t M, std::size_t N, std::size_t K, T alpha, const T* A,
                    std::size_t lda, const T* B, std::size_t ldb, T beta, T* C, std::size_t ldc)
{
    for (std::size_t i = 0; i < M; ++i)
        for (std::size_t j = 0; j < N; ++j) {
            double acc = 0;
            for (std::size_t k = 0; k < K; ++k) {
                const T a = ta == Trans::yes ? A[k * lda + i] : A[i * lda + k];
                const T b = tb == Trans::yes ? B[j * ldb + k] : B[k * ldb + j];
                acc += double(a) * double(b);
            }
            T& c = C[i * ldc + j];
            c = static_cast<T>(alpha * acc + (beta == T(0) ? 0.0 : double(beta) * double(c)));
        }
}

namespace detail {

// Below this many multiply-adds the fan-out to the pool costs more than it saves.
inline constexpr double gemm_parallel_macs = 1.0e6;

// ---- Fallback: Eigen's GEBP on mapped storage, cut into row or column panels across the pool.
template <class T>
using RowMat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class T>
using ColMat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
using Stride = Eigen::OuterStride<>;

// One panel: rows [r0, r1) and columns [c0, c1) of C.
template <class T>
void gemm_panel(Trans ta, Trans tb, std::size_t r0, std::size_t r1, std::size_t c0, std::size_t c1, std::size_t K,
                T alpha, const T* A, std::size_t lda, const T* B, std::size_t ldb, T beta, T* C, std::size_t ldc)
{
    const auto m = Eigen::Index(r1 - r0), n = Eigen::Index(c1 - c0), k = Eigen::Index(K);
    Eigen::Map<RowMat<T>, Eigen::Unaligned, Stride> c(C + r0 * ldc + c0, m, n, Stride(Eigen::Index(ldc)));
    auto product = [&](const auto& a) {
        auto run = [&](const auto& b) {
            if (beta == T(0)) c.noalias() = alpha * a * b;
            else {
                if (beta != T(1)) c *= beta;
                c.noalias() += alpha * a * b;
            }
        };
        // op(B) is (K, N): stored (K, N) row-major, or (N, K) row-major when transposed (a (K, N) column-major view).
        if (tb == Trans::no) run(Eigen::Map<const RowMat<T>, Eigen::Unaligned, Stride>(B + c0, k, n, Stride(Eigen::Index(ldb))));
        else run(Eigen::Map<const ColMat<T>, Eigen::Unaligned, Stride>(B + c0 * ldb, k, n, Stride(Eigen::Index(ldb))));
    };
    if (ta == Trans::no) product(Eigen::Map<const RowMat<T>, Eigen::Unaligned, Stride>(A + r0 * lda, m, k, Stride(Eigen::Index(lda))));
    else product(Eigen::Map<const ColMat<T>, Eigen::Unaligned, Stride>(A + r0, m, k, Stride(Eigen::Index(lda))));
}

// The whole product through Eigen (K > 0). Kept callable on every target: the bench times it as the baseline.
template <class T>
void gemm_eigen(Trans ta, Trans tb, std::size_t M, std::size_t N, std::size_t K, T alpha, const T* A, std::size_t lda,
                const T* B, std::size_t ldb, T beta, T* C, std::size_t ldc, ThreadPool* pool)
{
    const std::size_t threads = pool ? pool->size() : 1;
    if (threads == 1 || double(M) * double(N) * double(K) < gemm_parallel_macs) {
        gemm_panel(ta, tb, 0, M, 0, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
        return;
    }
    // Split the longer side of C; panels of the shorter side keep Eigen's packed B (or A) reused.
    if (M >= N)
        pool->parallel_for(M, [&](std::size_t r0, std::size_t r1) { gemm_panel(ta, tb, r0, r1, 0, N, K, alpha, A, lda, B, ldb, beta, C, ldc); });
    else
        pool->parallel_for(N, [&](std::size_t c0, std::size_t c1) { gemm_panel(ta, tb, 0, M, c0, c1, K, alpha, A, lda, B, ldb, beta, C, ldc); });
}

// ---- Fast path: packed, blocked, xsimd micro-kernel.
#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
namespace gemm_fast {

template <class T>
inline constexpr bool available = xsimd::has_simd_register<T, xsimd::default_arch>::value;

template <class T>
using batch = xsimd::batch<T, xsimd::default_arch>;

// The two operands as gemm_stripe reads them: stored matrices (op = transpose or not), or gathered rows.
template <class T>
struct Dense {
    Trans trans;
    const T* data;
    std::size_t ld;
};
template <class X>
inline constexpr bool is_gathered = false;
template <class T>
inline constexpr bool is_gathered<GatheredRows<T>> = true;
// op(A) = G^T for gathered rows G: op(A)[i, k] = G.at(k, i).
template <class T>
struct GatheredT {
    GatheredRows<T> g;
};
template <class X>
inline constexpr bool is_gathered_t = false;
template <class T>
inline constexpr bool is_gathered_t<GatheredT<T>> = true;

// A contiguous run of an A row inside one K block: `len` values at `offset` from the row's start.
struct Piece {
    std::size_t offset, len;
};
// Runs of gathered rows the micro-kernel takes (a conv: its kernel height); more go through a copy.
inline constexpr std::size_t max_pieces = 64;

// Tile and block sizes for T on the target, fixed at compile time.
template <class T>
struct Blocking {
    using arch = xsimd::default_arch;
    static constexpr std::size_t lanes = batch<T>::size;
    // AVX-512 and AArch64 have 32 vector registers, the others 16: 6 x nv accumulators, nv B
    // registers and one broadcast must fit (24 + 4 + 1, or 12 + 2 + 1 and a temporary without FMA).
    static constexpr bool wide_file = std::is_base_of_v<xsimd::avx512f, arch> || std::is_base_of_v<xsimd::neon64, arch>;
    static constexpr std::size_t mr = 6;
    static constexpr std::size_t nv = wide_file ? 4 : 2;
    // When C is one register wide (16 output channels on AVX-512) a 6-row tile keeps only six
    // sums in flight, fewer than the FMA units' latency x throughput (8 on Zen 4/5, Skylake-X).
    // Ten rows: enough sums, and their ten row pointers still fit the general registers (with
    // twelve GCC spills them: 12-row tiles measured 10-20 % slower than 10-row ones on Zen).
    static constexpr std::size_t mr_narrow = 10;
    static constexpr std::size_t nr = nv * lanes;
    // K block: an MR x KC sliver of A (9 KiB) stays in L1 while the kernel sweeps the B block; 384
    // floats keep the Swin widths (96, 192, 384) in one block, so C is loaded and stored once.
    static constexpr std::size_t kc = 1536 / sizeof(T);
    // B block (KC x NB, packed) in L2: 512 KiB, half of a Zen 4/5 or Sapphire Rapids core's L2.
    static constexpr std::size_t b_block_bytes = std::size_t{512} << 10;
    static constexpr std::size_t alignment = std::max<std::size_t>(64, batch<T>::arch_type::alignment());
};

// One per thread: pack buffers grown to the largest block they have held, then reused (no
// allocation in steady state).
template <class T>
struct Scratch {
    T* data = nullptr;
    std::size_t capacity = 0;
    Scratch() = default;
    Scratch(const Scratch&) = delete;
    Scratch& operator=(const Scratch&) = delete;
    ~Scratch() { release(); }
    T* reserve(std::size_t n)
    {
        if (n > capacity) {
            release();
            data = static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t{Blocking<T>::alignment}));
            capacity = n;
        }
        return data;
    }
    void release() noexcept
    {
        if (data) ::operator delete(data, std::align_val_t{Blocking<T>::alignment});
        data = nullptr;
        capacity = 0;
    }
};
template <class T>
Scratch<T>& scratch_b()
{
    thread_local Scratch<T> s;
    return s;
}
template <class T>
Scratch<T>& scratch_a()
{
    thread_local Scratch<T> s;
    return s;
}

// x * y + z in one rounding. xsimd 8.1 has no AVX-512 fma (its generic fallback is x * y + z, which
// Clang does not contract), so that one arch gets the intrinsic; FMA3, NEON and AArch64 go through xsimd.
template <class T>
PARALLAX_INLINE batch<T> fma(const batch<T>& x, const batch<T>& y, const batch<T>& z)
{
#if XSIMD_WITH_AVX512F
    if constexpr (std::is_base_of_v<xsimd::avx512f, xsimd::default_arch>) {
        if constexpr (std::is_same_v<T, float>) return _mm512_fmadd_ps(x, y, z);
        else return _mm512_fmadd_pd(x, y, z);
    }
#endif
    return xsimd::fma(x, y, z);
}

#if XSIMD_WITH_AVX2
// Lane i of the mask is all ones for i < n (maskload/maskstore read the sign bits).
template <class T>
PARALLAX_INLINE __m256i avx_mask(std::size_t n)
{
    if constexpr (std::is_same_v<T, float>) {
        const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        return _mm256_cmpgt_epi32(_mm256_set1_epi32(int(n)), lane);
    } else {
        const __m256i lane = _mm256_setr_epi64x(0, 1, 2, 3);
        return _mm256_cmpgt_epi64(_mm256_set1_epi64x(static_cast<long long>(n)), lane);
    }
}
#endif

// The first n < lanes entries at p (the rest of the register zero), and their store back: masked
// moves on AVX-512 and AVX2 (xsimd 8.1 has none), a register-sized buffer elsewhere.
template <class T>
PARALLAX_INLINE batch<T> load_partial(const T* p, std::size_t n)
{
#if XSIMD_WITH_AVX512F
    if constexpr (std::is_base_of_v<xsimd::avx512f, xsimd::default_arch>) {
        if constexpr (std::is_same_v<T, float>) return _mm512_maskz_loadu_ps(__mmask16((1u << n) - 1), p);
        else return _mm512_maskz_loadu_pd(__mmask8((1u << n) - 1), p);
    }
#endif
#if XSIMD_WITH_AVX2
    if constexpr (std::is_base_of_v<xsimd::avx2, xsimd::default_arch>) {
        if constexpr (std::is_same_v<T, float>) return _mm256_maskload_ps(p, avx_mask<T>(n));
        else return _mm256_maskload_pd(p, avx_mask<T>(n));
    }
#endif
    alignas(Blocking<T>::alignment) T buf[batch<T>::size] = {};
    for (std::size_t i = 0; i < n; ++i) buf[i] = p[i];
    return batch<T>::load_aligned(buf);
}
template <class T>
PARALLAX_INLINE void store_partial(T* p, std::size_t n, const batch<T>& x)
{
#if XSIMD_WITH_AVX512F
    if constexpr (std::is_base_of_v<xsimd::avx512f, xsimd::default_arch>) {
        if constexpr (std::is_same_v<T, float>) _mm512_mask_storeu_ps(p, __mmask16((1u << n) - 1), x);
        else _mm512_mask_storeu_pd(p, __mmask8((1u << n) - 1), x);
        return;
    }
#endif
#if XSIMD_WITH_AVX2
    if constexpr (std::is_base_of_v<xsimd::avx2, xsimd::default_arch>) {
        if constexpr (std::is_same_v<T, float>) _mm256_maskstore_ps(p, avx_mask<T>(n), x);
        else _mm256_maskstore_pd(p, avx_mask<T>(n), x);
        return;
    }
#endif
    alignas(Blocking<T>::alignment) T buf[batch<T>::size];
    x.store_aligned(buf);
    for (std::size_t i = 0; i < n; ++i) p[i] = buf[i];
}

template <std::size_t N, class F>
PARALLAX_INLINE void unroll(F&& f)
{
    [&]<std::size_t... I>(std::index_sequence<I...>) { (f(std::integral_constant<std::size_t, I>{}), ...); }(std::make_index_sequence<N>{});
}

// dst[j * ldd + i] = src[i * lds + j] for an L x L block, L = the register's lane count: log2(L)
// rounds of lane interleaves, which GCC and Clang lower to the target's permutes (vpermt2ps,
// zip1/zip2, unpcklps). xsimd 8.1 has no portable cross-lane shuffle (its AVX zip_lo stays within
// 128-bit halves), hence the vector extension; compilers without it take the scalar loop.
#if defined(__clang__) || (defined(__GNUC__) && __GNUC__ >= 12)  // __builtin_shufflevector
inline constexpr bool has_block_transpose = true;
template <class T, std::size_t L>
struct VectorExt {
    typedef T type __attribute__((vector_size(L * sizeof(T))));
};
template <class V, std::size_t L, std::size_t... I>
PARALLAX_INLINE V zip_lo(V a, V b, std::index_sequence<I...>)
{
    return __builtin_shufflevector(a, b, (I % 2 ? L + I / 2 : I / 2)...);
}
template <class V, std::size_t L, std::size_t... I>
PARALLAX_INLINE V zip_hi(V a, V b, std::index_sequence<I...>)
{
    return __builtin_shufflevector(a, b, (I % 2 ? L + L / 2 + I / 2 : L / 2 + I / 2)...);
}
template <class T>
PARALLAX_INLINE void transpose_block(const T* src, std::size_t lds, T* dst, std::size_t ldd)
{
    constexpr std::size_t L = batch<T>::size;
    using V = typename VectorExt<T, L>::type;
    V r[L], t[L];
#pragma GCC unroll 16
    for (std::size_t i = 0; i < L; ++i) std::memcpy(&r[i], src + i * lds, sizeof(V));
    // Each round moves one bit of the lane index into the row index and back (a perfect shuffle).
#pragma GCC unroll 4
    for (std::size_t s = 1; s < L; s *= 2) {
#pragma GCC unroll 16
        for (std::size_t i = 0; i < L / 2; ++i) {
            t[2 * i] = zip_lo<V, L>(r[i], r[i + L / 2], std::make_index_sequence<L>{});
            t[2 * i + 1] = zip_hi<V, L>(r[i], r[i + L / 2], std::make_index_sequence<L>{});
        }
#pragma GCC unroll 16
        for (std::size_t i = 0; i < L; ++i) r[i] = t[i];
    }
#pragma GCC unroll 16
    for (std::size_t i = 0; i < L; ++i) std::memcpy(dst + i * ldd, &r[i], sizeof(V));
}
#else
inline constexpr bool has_block_transpose = false;
template <class T>
void transpose_block(const T*, std::size_t, T*, std::size_t) {}
#endif

// op(B)[k0 : k0 + kc, j0 : j0 + nb] into panels of NR columns, k-major (panel[k * width + c]);
// the last panel is `width` = cols rounded up to whole registers, zero-padded.
template <class T>
void pack_b(Trans tb, const T* B, std::size_t ldb, std::size_t j0, std::size_t nb, std::size_t k0, std::size_t kc, T* dst)
{
    constexpr std::size_t nr = Blocking<T>::nr, lanes = Blocking<T>::lanes;
    for (std::size_t q = 0; q < nb; q += nr) {
        const std::size_t cols = std::min(nr, nb - q), width = (cols + lanes - 1) / lanes * lanes;
        if (tb == Trans::no) {
            const T* src = B + k0 * ldb + j0 + q;
            for (std::size_t k = 0; k < kc; ++k, src += ldb) {
                T* d = dst + k * width;
                if (cols == nr) unroll<Blocking<T>::nv>([&](auto v) { batch<T>::load_unaligned(src + v * lanes).store_aligned(d + v * lanes); });
                else {
                    std::size_t c = 0;
                    for (; c + lanes <= cols; c += lanes) batch<T>::load_unaligned(src + c).store_aligned(d + c);
                    if (c < cols) load_partial(src + c, cols - c).store_aligned(d + c);  // zero-fills the padding
                }
            }
        } else {
            // op(B)[k, j] = B[j * ldb + k]: each column of the panel is a contiguous row of B.
            // Whole lanes x lanes blocks go through registers; the ragged rest, four columns at a
            // time, so each written line takes four values per visit.
            const T* src = B + (j0 + q) * ldb + k0;
            std::size_t c = 0, k_blocked = 0;
            if constexpr (has_block_transpose) {
                k_blocked = kc / lanes * lanes;
                for (; c + lanes <= cols; c += lanes)
                    for (std::size_t k = 0; k < k_blocked; k += lanes) transpose_block(src + c * ldb + k, ldb, dst + k * width + c, width);
                for (std::size_t c2 = 0; c2 < c; ++c2)
                    for (std::size_t k = k_blocked; k < kc; ++k) dst[k * width + c2] = src[c2 * ldb + k];
            }
            for (; c + 4 <= cols; c += 4) {
                const T *s0 = src + c * ldb, *s1 = s0 + ldb, *s2 = s1 + ldb, *s3 = s2 + ldb;
                T* d = dst + c;
                for (std::size_t k = 0; k < kc; ++k, d += width) {
                    d[0] = s0[k];
                    d[1] = s1[k];
                    d[2] = s2[k];
                    d[3] = s3[k];
                }
            }
            for (; c < cols; ++c) {
                const T* s = src + c * ldb;
                for (std::size_t k = 0; k < kc; ++k) dst[k * width + c] = s[k];
            }
            if (cols < width)
                for (std::size_t k = 0; k < kc; ++k) std::fill(dst + k * width + cols, dst + (k + 1) * width, T(0));
        }
        dst += kc * width;
    }
}

// The same panels from gathered rows (op(B) = B): each panel row is the row's runs that fall in
// [j0 + q, j0 + q + cols), copied a register at a time; the padding is zeroed.
template <class T>
void pack_b(const GatheredRows<T>& B, std::size_t j0, std::size_t nb, std::size_t k0, std::size_t kc, T* dst)
{
    constexpr std::size_t nr = Blocking<T>::nr, lanes = Blocking<T>::lanes;
    using V = batch<T>;
    for (std::size_t q = 0; q < nb; q += nr) {
        const std::size_t cols = std::min(nr, nb - q), width = (cols + lanes - 1) / lanes * lanes;
        for (std::size_t k = 0; k < kc; ++k) {
            const T* row = B.base + B.row_offset[k0 + k];
            T* d = dst + k * width;
            for (std::size_t j = j0 + q, end = j0 + q + cols; j < end;) {
                const std::size_t seg = j / B.seg_len, at = j - seg * B.seg_len, n = std::min(B.seg_len - at, end - j);
                const T* src = row + seg * B.seg_stride + at;
                T* out = d + (j - j0 - q);
                std::size_t c = 0;
                for (; c + lanes <= n; c += lanes) V::load_unaligned(src + c).store_unaligned(out + c);
                if (c < n) store_partial(out + c, n - c, load_partial(src + c, n - c));
                j += n;
            }
            if (cols < width) std::fill(d + cols, d + width, T(0));
        }
        dst += kc * width;
    }
}

// op(A)[i0 : i0 + rows, k0 : k0 + kc] with op(A)[i, k] = A[k * lda + i] into an MR x kc sliver,
// k-major (dst[k * MR + r]); rows past `rows` are zero.
template <class T>
void pack_a_transposed(const T* A, std::size_t lda, std::size_t i0, std::size_t rows, std::size_t k0, std::size_t kc, T* dst)
{
    constexpr std::size_t mr = Blocking<T>::mr;
    const T* src = A + k0 * lda + i0;
    if (rows == mr)
        for (std::size_t k = 0; k < kc; ++k, src += lda, dst += mr) unroll<mr>([&](auto r) { dst[r] = src[r]; });
    else
        for (std::size_t k = 0; k < kc; ++k, src += lda, dst += mr)
            for (std::size_t r = 0; r < mr; ++r) dst[r] = r < rows ? src[r] : T(0);
}

// Where the micro-kernel reads op(A)[r, k]:
//   unit:   MR row pointers with unit k stride, the K block being `pieces` runs at the same offsets
//           from every row pointer (one run for A as stored; a gathered A's segments otherwise);
//   stride: consecutive rows at a k stride (A transposed as stored, stride lda; or a packed sliver, stride MR);
//   table:  consecutive rows at k offsets from a table (a gathered matrix transposed: its row offsets).
enum class AStep { unit, stride, table };
template <class T, AStep Step, std::size_t MR = Blocking<T>::mr>
struct ASliver {
    const T* row[MR];
    std::size_t k_stride;
    const std::size_t* k_index;
    const Piece* pieces;
    std::size_t n_pieces;
};

// C[0 : rows, 0 : cols] (row stride ldc) = alpha * sliver(A) * panel(B) + beta * C, NV registers wide.
// C is read only when beta != 0. A ragged last register takes the same vector arithmetic through a
// partial load and store, so an element's bits do not depend on where the tile edges fall.
template <class T, std::size_t NV, AStep Step, std::size_t MR>
PARALLAX_INLINE void micro_kernel(std::size_t kc, const ASliver<T, Step, MR>& a, const T* PARALLAX_RESTRICT b, T* c,
                                  std::size_t ldc, std::size_t rows, std::size_t cols, T alpha, T beta)
{
    using V = batch<T>;
    constexpr std::size_t mr = MR, lanes = V::size, width = NV * lanes;
#if defined(__GNUC__) || defined(__clang__)
    for (std::size_t r = 0; r < rows; ++r)
        for (std::size_t v = 0; v < NV; ++v) __builtin_prefetch(c + r * ldc + v * lanes, 1);
#endif
    // Plain constant-bound loops, fully unrolled: GCC and Clang then keep acc in registers (through
    // lambdas they spill it to the stack).
    V acc[mr][NV];
#pragma GCC unroll 16
    for (std::size_t r = 0; r < mr; ++r)
#pragma GCC unroll 8
        for (std::size_t v = 0; v < NV; ++v) acc[r][v] = V(T(0));
    // The same k order and FMA chain per element whatever the runs: a gathered A gives the bits of its copy.
    constexpr bool unit = Step == AStep::unit;
    const std::size_t n_pieces = unit ? a.n_pieces : 1;
    for (std::size_t p = 0; p < n_pieces; ++p) {
        const T* rp[mr];
#pragma GCC unroll 16
        for (std::size_t r = 0; r < mr; ++r) rp[r] = unit ? a.row[r] + a.pieces[p].offset : a.row[0] + r;
        const std::size_t len = unit ? a.pieces[p].len : kc;
        for (std::size_t k = 0; k < len; ++k, b += width) {
            const std::size_t at = Step == AStep::unit ? k : Step == AStep::stride ? k * a.k_stride : a.k_index[k];
            V bv[NV];
#pragma GCC unroll 8
            for (std::size_t v = 0; v < NV; ++v) bv[v] = V::load_aligned(b + v * lanes);
#pragma GCC unroll 16
            for (std::size_t r = 0; r < mr; ++r) {
                const V ar(rp[r][at]);
#pragma GCC unroll 8
                for (std::size_t v = 0; v < NV; ++v) acc[r][v] = fma<T>(ar, bv[v], acc[r][v]);
            }
        }
    }
    const V va(alpha), vb(beta);
    auto finish = [&](V x, const V& old) {
        if (alpha != T(1)) x = x * va;
        if (beta == T(0)) return x;
        return beta == T(1) ? x + old : fma<T>(vb, old, x);
    };
    const std::size_t full = cols / lanes, tail = cols % lanes;
#pragma GCC unroll 16
    for (std::size_t r = 0; r < mr; ++r) {
        if (r >= rows) break;
        T* cr = c + r * ldc;
#pragma GCC unroll 8
        for (std::size_t v = 0; v < NV; ++v) {
            T* p = cr + v * lanes;
            if (v < full) finish(acc[r][v], beta == T(0) ? V(T(0)) : V::load_unaligned(p)).store_unaligned(p);
            else if (v == full && tail) store_partial(p, tail, finish(acc[r][v], beta == T(0) ? V(T(0)) : load_partial(p, tail)));
        }
    }
}

// The narrowest kernel that covers `cols` < NR columns: whole registers only, so an edge of 8 floats
// costs one register row, not NR. Edges that need every register (a ragged last one) take the
// full-width kernel inline; the narrower ones are never inlined: one copy per Step serves every
// sweep (inlined, each sweep held NV - 1 more unrolled kernels, a third of GCC's time on gemm in every
// program), and they are the last panel of a row, rarely where the time goes.
template <class T, AStep Step>
PARALLAX_NOINLINE void micro_kernel_narrow(std::size_t kc, const ASliver<T, Step>& a, const T* b, T* c, std::size_t ldc,
                                           std::size_t rows, std::size_t cols, T alpha, T beta)
{
    constexpr std::size_t lanes = Blocking<T>::lanes;
    const std::size_t nv = (cols + lanes - 1) / lanes;
    unroll<Blocking<T>::nv - 1>([&](auto v) {
        if (v + 1 == nv) micro_kernel<T, decltype(v)::value + 1, Step>(kc, a, b, c, ldc, rows, cols, alpha, beta);
    });
}
template <class T, AStep Step>
PARALLAX_INLINE void micro_kernel_edge(std::size_t kc, const ASliver<T, Step>& a, const T* b, T* c, std::size_t ldc,
                                       std::size_t rows, std::size_t cols, T alpha, T beta)
{
    if (cols > (Blocking<T>::nv - 1) * Blocking<T>::lanes) micro_kernel<T, Blocking<T>::nv, Step>(kc, a, b, c, ldc, rows, cols, alpha, beta);
    else micro_kernel_narrow(kc, a, b, c, ldc, rows, cols, alpha, beta);
}

// The runs of gathered rows that make up columns [k0, k0 + kc) of A, as offsets from a row's start.
template <class T>
std::size_t gathered_pieces(const GatheredRows<T>& a, std::size_t k0, std::size_t kc, Piece* out)
{
    std::size_t n = 0;
    for (std::size_t k = k0; k < k0 + kc; ++n) {
        const std::size_t seg = k / a.seg_len, at = k - seg * a.seg_len, len = std::min(a.seg_len - at, k0 + kc - k);
        out[n] = {seg * a.seg_stride + at, len};
        k += len;
    }
    return n;
}

// C[i : i + rows, j0 : j0 + nb] (c points at C[i, j0]) from one sliver of op(A), a packed B panel
// at a time. Out of line and keyed on the sliver alone: every operand pairing that reads A the same
// way shares one compiled copy (each was a copy of its own).
template <class T, class Sliver>
PARALLAX_NOINLINE void sweep_panels(std::size_t kc, const Sliver& sliver, const T* pb, std::size_t nb, T* c, std::size_t ldc, std::size_t rows,
                                    T alpha, T beta)
{
    constexpr std::size_t nr = Blocking<T>::nr;
    for (std::size_t q = 0; q < nb; q += nr, pb += kc * nr) {
        const std::size_t cols = std::min(nr, nb - q);
        if (cols == nr) micro_kernel<T, Blocking<T>::nv>(kc, sliver, pb, c + q, ldc, rows, cols, alpha, beta);
        else micro_kernel_edge(kc, sliver, pb, c + q, ldc, rows, cols, alpha, beta);
    }
}

// The stripe C[m0 : m1, n0 : n1] on the calling thread; A and B are Dense<T> or GatheredRows<T>.
template <class T, class ASrc, class BSrc>
void gemm_stripe(const ASrc& A, const BSrc& B, std::size_t m0, std::size_t m1, std::size_t n0, std::size_t n1, std::size_t K,
                 T alpha, T beta, T* C, std::size_t ldc)
{
    using Bl = Blocking<T>;
    constexpr std::size_t mr = Bl::mr, nr = Bl::nr;
    constexpr bool gathered_a = is_gathered<ASrc>;
    const bool trans_a = [&] {
        if constexpr (gathered_a) return false;
        else if constexpr (is_gathered_t<ASrc>) return true;
        else return A.trans == Trans::yes;
    }();
    // Equal K blocks (300 -> 150 + 150, not 256 + 44). They depend on K alone: same sums on any split.
    const std::size_t k_blocks = (K + Bl::kc - 1) / Bl::kc, kc_max = (K + k_blocks - 1) / k_blocks;
    const std::size_t nb_max = std::min((n1 - n0 + nr - 1) / nr * nr, std::max(nr, Bl::b_block_bytes / sizeof(T) / kc_max / nr * nr));
    // Each thread's buffers take their largest possible size at its first product, whatever the
    // shape: which thread runs which stripe is decided at run time, so growing to the current
    // shape would allocate whenever a thread first meets a larger one (no steady state).
    T* pb = scratch_b<T>().reserve(std::max(nb_max * kc_max, nr * Bl::kc + Bl::b_block_bytes / sizeof(T)));
    T* pa = trans_a ? scratch_a<T>().reserve(mr * Bl::kc) : nullptr;
    Piece pieces[max_pieces];
    for (std::size_t k0 = 0; k0 < K; k0 += kc_max) {
        const std::size_t kc = std::min(kc_max, K - k0);
        const T b_eff = k0 == 0 ? beta : T(1);  // later K blocks add to what the first one wrote
        std::size_t n_pieces = 1;
        pieces[0] = {0, kc};
        if constexpr (gathered_a) n_pieces = gathered_pieces(A, k0, kc, pieces);
        // MR row pointers of op(A) from row i at column k0; rows past m1 read row i again (valid
        // memory, results never stored).
        auto rows_at = [&](auto& s, std::size_t i) {
            constexpr std::size_t n = std::extent_v<decltype(s.row)>;
            for (std::size_t r = 0; r < n; ++r) {
                const std::size_t row = i + r < m1 ? i + r : i;
                if constexpr (gathered_a) s.row[r] = A.base + A.row_offset[row];
                else if constexpr (!is_gathered_t<ASrc>) s.row[r] = A.data + row * A.ld + k0;
            }
            s.pieces = pieces;
            s.n_pieces = n_pieces;
        };
        for (std::size_t j0 = n0; j0 < n1; j0 += nb_max) {
            const std::size_t nb = std::min(nb_max, n1 - j0);
            if constexpr (is_gathered<BSrc>) pack_b(B, j0, nb, k0, kc, pb);
            else pack_b(B.trans, B.data, B.ld, j0, nb, k0, kc, pb);
            auto sweep = [&](const auto& sliver, std::size_t i, std::size_t rows) {
                sweep_panels(kc, sliver, pb, nb, C + i * ldc + j0, ldc, rows, alpha, b_eff);
            };
            if constexpr (is_gathered_t<ASrc>) {
                // op(A)'s rows are the gathered matrix's columns: consecutive within one of its runs,
                // so tiles end where runs end and read in place, k at the offsets of the gathered rows.
                const GatheredRows<T>& g = A.g;
                for (std::size_t i = m0; i < m1;) {
                    const std::size_t seg = i / g.seg_len, end = std::min(m1, (seg + 1) * g.seg_len);
                    const T* first = g.base + seg * g.seg_stride + (i - seg * g.seg_len);
                    if (nb <= Bl::lanes && i + Bl::mr_narrow <= end) {
                        ASliver<T, AStep::table, Bl::mr_narrow> t{};
                        t.row[0] = first;
                        t.k_index = g.row_offset + k0;
                        micro_kernel<T, 1>(kc, t, pb, C + i * ldc + j0, ldc, Bl::mr_narrow, nb, alpha, b_eff);
                        i += Bl::mr_narrow;
                        continue;
                    }
                    const std::size_t rows = std::min(mr, end - i);
                    if (rows == mr) {
                        ASliver<T, AStep::table> t{};
                        t.row[0] = first;
                        t.k_index = g.row_offset + k0;
                        sweep(t, i, rows);
                    } else {  // a ragged tile would read past its run: a zero-padded copy instead
                        for (std::size_t k = 0; k < kc; ++k)
                            for (std::size_t r = 0; r < mr; ++r) pa[k * mr + r] = r < rows ? first[g.row_offset[k0 + k] + r] : T(0);
                        ASliver<T, AStep::stride> t{};
                        t.row[0] = pa;
                        t.k_stride = mr;
                        sweep(t, i, rows);
                    }
                    i += rows;
                }
            } else {
                std::size_t i = m0;
                if (nb <= Bl::lanes)
                    for (constexpr std::size_t mrn = Bl::mr_narrow; i + mrn <= m1; i += mrn) {
                        T* c = C + i * ldc + j0;
                        if (!trans_a) {
                            ASliver<T, AStep::unit, mrn> s{};
                            rows_at(s, i);
                            micro_kernel<T, 1>(kc, s, pb, c, ldc, mrn, nb, alpha, b_eff);
                        } else if constexpr (!gathered_a) {
                            ASliver<T, AStep::stride, mrn> s{};
                            s.row[0] = A.data + k0 * A.ld + i;
                            s.k_stride = A.ld;
                            micro_kernel<T, 1>(kc, s, pb, c, ldc, mrn, nb, alpha, b_eff);
                        }
                    }
                for (; i < m1; i += mr) {
                    const std::size_t rows = std::min(mr, m1 - i);
                    if (!trans_a) {
                        ASliver<T, AStep::unit> s{};
                        rows_at(s, i);
                        sweep(s, i, rows);
                    } else if constexpr (!gathered_a) {
                        ASliver<T, AStep::stride> s{};
                        s.k_stride = A.ld;
                        if (rows == mr && nb <= 2 * nr) {
                            s.row[0] = A.data + k0 * A.ld + i;  // read in place: a packed copy would serve only one or two panels
                        } else {
                            pack_a_transposed(A.data, A.ld, i, rows, k0, kc, pa);
                            s.row[0] = pa;
                            s.k_stride = mr;
                        }
                        sweep(s, i, rows);
                    }
                }
            }
        }
    }
}

template <class T, class ASrc, class BSrc>
void gemm(const ASrc& A, const BSrc& B, std::size_t M, std::size_t N, std::size_t K, T alpha, T beta, T* C, std::size_t ldc,
          ThreadPool* pool)
{
    using Bl = Blocking<T>;
    auto stripe = [&](std::size_t m0, std::size_t m1, std::size_t n0, std::size_t n1) {
        gemm_stripe(A, B, m0, m1, n0, n1, K, alpha, beta, C, ldc);
    };
    const std::size_t threads = pool ? pool->size() : 1;
    if (threads == 1 || double(M) * double(N) * double(K) < gemm_parallel_macs) return stripe(0, M, 0, N);
    // Stripes along the longer side of C, in whole micro-rows (M) or whole registers (N): each thread
    // repacks the shorter side's operand, the smaller duplicate.
    if (M >= N) {
        const std::size_t units = (M + Bl::mr - 1) / Bl::mr;
        pool->parallel_for(units, [&](std::size_t u0, std::size_t u1) { stripe(u0 * Bl::mr, std::min(M, u1 * Bl::mr), 0, N); });
    } else {
        const std::size_t units = (N + Bl::lanes - 1) / Bl::lanes;
        pool->parallel_for(units, [&](std::size_t u0, std::size_t u1) { stripe(0, M, u0 * Bl::lanes, std::min(N, u1 * Bl::lanes)); });
    }
}

}  // namespace gemm_fast
#endif

}  // namespace detail

// True when gemm<T> runs the packed xsimd kernel on this target (false: Eigen's GEBP).
template <class T>
inline constexpr bool gemm_has_fast_path =
#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
    detail::gemm_fast::available<T>;
#else
    false;
#endif

template <class T>
void gemm(Trans ta, Trans tb, std::size_t M, std::size_t N, std::size_t K, T alpha, const T* A, std::size_t lda,
          const T* B, std::size_t ldb, T beta, T* C, std::size_t ldc, ThreadPool* pool = nullptr)
{
    if (M == 0 || N == 0) return;
    if (K == 0 || alpha == T(0)) {  // BLAS semantics: C = beta * C, and C is not read when beta == 0
        for (std::size_t i = 0; i < M; ++i)
            for (std::size_t j = 0; j < N; ++j) C[i * ldc + j] = beta == T(0) ? T(0) : beta * C[i * ldc + j];
        return;
    }
    // Eigen's GEBP only where the packed kernel is missing: discarded, it costs a program no compile time.
#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
    if constexpr (detail::gemm_fast::available<T>)
        detail::gemm_fast::gemm(detail::gemm_fast::Dense<T>{ta, A, lda}, detail::gemm_fast::Dense<T>{tb, B, ldb}, M, N, K,
                                alpha, beta, C, ldc, pool);
    else
#endif
        detail::gemm_eigen(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc, pool);
}

namespace detail {

// The gathered products: the fast path reads the rows in place; elsewhere they are copied out first.
template <class T, class Fast, class Copied>
void gemm_gathered(std::size_t rows, std::size_t cols, const GatheredRows<T>& g, Fast&& fast, Copied&& copied)
{
    PARALLAX_ASSERT(g.seg_len > 0, "parallax::gemm: gathered rows need seg_len > 0");
#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
    if constexpr (gemm_fast::available<T>) {
        if ((cols + g.seg_len - 1) / g.seg_len <= gemm_fast::max_pieces) return fast();
    }
#else
    (void)fast;
#endif
    std::vector<T> dense(rows * cols);
    g.copy_to(rows, cols, dense.data());
    copied(dense.data());
}

}  // namespace detail

// C = alpha * op(A) * op(B) + beta * C with A gathered: (M, K), a convolution without im2col; or,
// transposed, (K, M): a conv's weight gradient as dW^T = col^T dy, which packs only dy (the better
// form for few output channels). The fast path gives the bits of gemm on the copied-out A, for any
// thread count.
template <class T>
void gemm(Trans ta, const GatheredRows<T>& A, Trans tb, std::size_t M, std::size_t N, std::size_t K, T alpha, const T* B,
          std::size_t ldb, T beta, T* C, std::size_t ldc, ThreadPool* pool = nullptr)
{
    if (M == 0 || N == 0 || K == 0 || alpha == T(0)) return gemm(ta, tb, M, N, K, alpha, B, 0, B, ldb, beta, C, ldc, pool);
    const bool t = ta == Trans::yes;
    detail::gemm_gathered(t ? K : M, t ? M : K, A, [&] {
#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
        namespace f = detail::gemm_fast;
        if (t) f::gemm(f::GatheredT<T>{A}, f::Dense<T>{tb, B, ldb}, M, N, K, alpha, beta, C, ldc, pool);
        else f::gemm(A, f::Dense<T>{tb, B, ldb}, M, N, K, alpha, beta, C, ldc, pool);
#endif
    }, [&](const T* a) { gemm(ta, tb, M, N, K, alpha, a, t ? M : K, B, ldb, beta, C, ldc, pool); });
}

// C = alpha * op(A) * B + beta * C with B (K, N) gathered (a convolution's weight gradient).
template <class T>
void gemm(Trans ta, std::size_t M, std::size_t N, std::size_t K, T alpha, const T* A, std::size_t lda, const GatheredRows<T>& B,
          T beta, T* C, std::size_t ldc, ThreadPool* pool = nullptr)
{
    if (M == 0 || N == 0 || K == 0 || alpha == T(0)) return gemm(ta, Trans::no, M, N, K, alpha, A, lda, A, 0, beta, C, ldc, pool);
    detail::gemm_gathered(K, N, B, [&] {
#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
        detail::gemm_fast::gemm(detail::gemm_fast::Dense<T>{ta, A, lda}, B, M, N, K, alpha, beta, C, ldc, pool);
#endif
    }, [&](const T* b) { gemm(ta, Trans::no, M, N, K, alpha, A, lda, b, N, beta, C, ldc, pool); });
}

}  // namespace parallax
