// parallax/core/gemm.hpp: C = alpha * op(A) * op(B) + beta * C on row-major float/double matrices.
//
// The fast path maps our storage with Eigen::Map and runs Eigen's blocked GEBP kernel, which uses
// AVX-512 (or AVX2, NEON, SSE) when the compiler targets it; large products are cut into column or
// row panels across the thread pool. `gemm_reference` is the naive triple loop the tests and the
// bench check it against. A is (M, K) with leading dimension lda, or (K, M) when trans_a.
//   parallax::gemm(parallax::Trans::no, parallax::Trans::yes, M, N, K, 1.f, x, K, w, K, 0.f, y, N, &pool);
#pragma once

#include "parallax/core/thread_pool.hpp"

#include <Eigen/Core>

#include <cstddef>

namespace parallax {

enum class Trans : bool { no = false, yes = true };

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
}  // namespace detail

template <class T>
void gemm(Trans ta, Trans tb, std::size_t M, std::size_t N, std::size_t K, T alpha, const T* A, std::size_t lda,
          const T* B, std::size_t ldb, T beta, T* C, std::size_t ldc, ThreadPool* pool = nullptr)
{
    if (M == 0 || N == 0) return;
    if (K == 0) {  // Eigen would leave C untouched; BLAS semantics scale it by beta
        for (std::size_t i = 0; i < M; ++i)
            for (std::size_t j = 0; j < N; ++j) C[i * ldc + j] = beta == T(0) ? T(0) : beta * C[i * ldc + j];
        return;
    }
    // Below ~2 MFLOP the fan-out costs more than it saves.
    const std::size_t threads = pool ? pool->size() : 1;
    if (threads == 1 || double(M) * double(N) * double(K) < 1.0e6) {
        detail::gemm_panel(ta, tb, 0, M, 0, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
        return;
    }
    // Split the longer side of C; panels of the shorter side keep Eigen's packed B (or A) reused.
    if (M >= N) {
        pool->parallel_for(M, [&](std::size_t r0, std::size_t r1) {
            detail::gemm_panel(ta, tb, r0, r1, 0, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
        });
    } else {
        pool->parallel_for(N, [&](std::size_t c0, std::size_t c1) {
            detail::gemm_panel(ta, tb, 0, M, c0, c1, K, alpha, A, lda, B, ldb, beta, C, ldc);
        });
    }
}

}  // namespace parallax
