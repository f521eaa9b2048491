#include "parallax/layers/detail/window_attention_kernels.hpp"

#include "parallax/core/random.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

using namespace parallax;

// The dispatched tiles (xsimd where the target has registers for T) against the scalar reference,
// on padded layouts with random data; N and D cover whole registers, tails and tiny heads.
template <class T, std::size_t N, std::size_t D>
void check_tiles(std::uint64_t seed)
{
    using L = detail::TileLayout<T, N, D>;
    static_assert(L::np >= N && L::dp >= D && L::np % L::lanes == 0 && L::dp % L::lanes == 0);
    Rng rng(seed);
    auto tile = [&](std::size_t rows, std::size_t cols, std::size_t ld, T scale) {
        std::vector<T> t(L::tile, T(0));
        for (std::size_t r = 0; r < rows; ++r)
            for (std::size_t c = 0; c < cols; ++c) t[r * ld + c] = T(rng.normal()) * scale;
        return t;
    };
    const auto q = tile(N, D, L::dp, T(1)), kt = tile(D, N, L::np, T(1)), v = tile(N, D, L::dp, T(1));
    auto bias = tile(N, N, L::np, T(0.5));
    for (std::size_t i = 0; i < N; ++i) {
        bias[i * L::np + (i * 7) % N] = T(-100);   // masked entries, as the shift mask
        for (std::size_t j = N; j < L::np; ++j) bias[i * L::np + j] = -std::numeric_limits<T>::infinity();
    }
    std::vector<T> p(L::tile), o(L::tile), pr(L::tile), orf(L::tile);
    detail::attention_forward<T, N, D>(q.data(), kt.data(), v.data(), bias.data(), p.data(), o.data());
    detail::reference::attention_forward<T, N, D>(q.data(), kt.data(), v.data(), bias.data(), pr.data(), orf.data());
    const double tol = sizeof(T) == 4 ? 1e-5 : 1e-12;
    for (std::size_t i = 0; i < N; ++i) {
        double sum = 0;
        for (std::size_t j = 0; j < L::np; ++j) {
            REQUIRE(std::abs(double(p[i * L::np + j]) - double(pr[i * L::np + j])) < tol);
            sum += double(p[i * L::np + j]);
        }
        CHECK(sum == doctest::Approx(1.0).epsilon(tol * 10));
        for (std::size_t e = 0; e < D; ++e) REQUIRE(std::abs(double(o[i * L::dp + e]) - double(orf[i * L::dp + e])) < tol * 10);
    }

    // Backward on the reference probabilities.
    const auto k = tile(N, D, L::dp, T(1)), vt = tile(D, N, L::np, T(1)), dout = tile(N, D, L::dp, T(1));
    std::vector<T> ds(L::tile), dq(L::tile), dk(L::tile), dv(L::tile), db(L::tile, T(0.25));
    std::vector<T> dsr(L::tile), dqr(L::tile), dkr(L::tile), dvr(L::tile), dbr(L::tile, T(0.25));
    detail::attention_backward<T, N, D>(q.data(), k.data(), vt.data(), pr.data(), dout.data(), ds.data(), db.data(), dq.data(), dk.data(), dv.data());
    detail::reference::attention_backward<T, N, D>(q.data(), k.data(), vt.data(), pr.data(), dout.data(), dsr.data(), dbr.data(), dqr.data(),
                                                   dkr.data(), dvr.data());
    for (std::size_t i = 0; i < N; ++i) {
        for (std::size_t j = 0; j < N; ++j) REQUIRE(std::abs(double(db[i * L::np + j]) - double(dbr[i * L::np + j])) < tol * 10);
        for (std::size_t e = 0; e < D; ++e) {
            REQUIRE(std::abs(double(dq[i * L::dp + e]) - double(dqr[i * L::dp + e])) < tol * 10);
            REQUIRE(std::abs(double(dk[i * L::dp + e]) - double(dkr[i * L::dp + e])) < tol * 10);
            REQUIRE(std::abs(double(dv[i * L::dp + e]) - double(dvr[i * L::dp + e])) < tol * 10);
        }
    }
}

TEST_CASE_TEMPLATE("window attention tiles: the fast path matches the scalar reference", T, float, double)
{
    INFO("simd: ", kernels::uses_simd<T>, ", lanes ", detail::attention_lanes<T>());
    check_tiles<T, 64, 32>(1);   // window 8, head dim 32: the nets' shape
    check_tiles<T, 49, 32>(2);   // window 7: a padded tail of 15 keys
    check_tiles<T, 16, 32>(3);   // window 4
    check_tiles<T, 36, 24>(4);   // window 6, a head dim that is not a power of two
    check_tiles<T, 4, 3>(5);     // tiny: padding in both directions
}

// The reference itself against a direct evaluation of softmax(q k^T + bias) v for one case.
TEST_CASE("window attention tiles: the reference is softmax(q k^T + bias) v")
{
    using L = detail::TileLayout<double, 2, 1>;
    std::vector<double> q(L::tile, 0.0), kt(L::tile, 0.0), v(L::tile, 0.0), bias(L::tile, 0.0), p(L::tile), o(L::tile);
    q[0] = 1, q[L::dp] = 2;          // q = [1; 2]
    kt[0] = 3, kt[1] = -1;           // k = [3; -1]
    v[0] = 5, v[L::dp] = 7;          // v = [5; 7]
    bias[1] = 0.5;                   // bias(0, 1)
    for (std::size_t i = 0; i < 2; ++i)
        for (std::size_t j = 2; j < L::np; ++j) bias[i * L::np + j] = -std::numeric_limits<double>::infinity();
    detail::reference::attention_forward<double, 2, 1>(q.data(), kt.data(), v.data(), bias.data(), p.data(), o.data());
    const double a0 = std::exp(3.0), a1 = std::exp(-1.0 + 0.5), b0 = std::exp(6.0), b1 = std::exp(-2.0);
    CHECK(p[0] == doctest::Approx(a0 / (a0 + a1)));
    CHECK(o[0] == doctest::Approx((5 * a0 + 7 * a1) / (a0 + a1)));
    CHECK(o[L::dp] == doctest::Approx((5 * b0 + 7 * b1) / (b0 + b1)));
}
