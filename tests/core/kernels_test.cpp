#include "parallax/core/kernels.hpp"

#include "parallax/core/random.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

using namespace parallax;

namespace {

// Lengths around every register width (1, 2, 4, 8, 16 lanes) so both the body and the tail run.
const std::size_t lengths[] = {0, 1, 3, 7, 8, 15, 16, 17, 31, 33, 64, 100};

template <class T>
std::vector<T> random_vector(std::size_t n, std::uint64_t seed, double lo = -4, double hi = 4)
{
    Rng rng(seed);
    std::vector<T> v(n);
    for (auto& x : v) x = T(rng.uniform_double(lo, hi));
    return v;
}

template <class T>
double tol()
{
    return std::is_same_v<T, float> ? 2e-6 : 1e-13;  // 1 + erf(x) cancels for x < -2
}

template <class T>
void check_close(const std::vector<T>& got, const std::vector<T>& want, double rel)
{
    REQUIRE(got.size() == want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
        INFO("i = " << i << " got " << got[i] << " want " << want[i]);
        CHECK(std::abs(double(got[i]) - double(want[i])) <= rel * std::max(1.0, std::abs(double(want[i]))));
    }
}

}  // namespace

TEST_CASE_TEMPLATE("kernels: activations, fast path equals the reference on ragged lengths", T, float, double)
{
    for (std::size_t n : lengths) {
        CAPTURE(n);
        const auto x = random_vector<T>(n, 1 + n);
        const auto dy = random_vector<T>(n, 100 + n);
        std::vector<T> a(n), b(n), ya(n), yb(n);

        kernels::relu_forward(x.data(), a.data(), n);
        kernels::reference::relu_forward(x.data(), b.data(), n);
        check_close(a, b, 0);
        kernels::relu_backward(x.data(), dy.data(), a.data(), n);
        kernels::reference::relu_backward(x.data(), dy.data(), b.data(), n);
        check_close(a, b, 0);

        kernels::gelu_forward(x.data(), a.data(), n);
        kernels::reference::gelu_forward(x.data(), b.data(), n);
        check_close(a, b, tol<T>());
        kernels::gelu_backward(x.data(), dy.data(), a.data(), n);
        kernels::reference::gelu_backward(x.data(), dy.data(), b.data(), n);
        check_close(a, b, tol<T>());
        // The fused pass gives the bits of the two passes it replaces, fast and reference alike.
        for (bool fast : {true, false}) {
            CAPTURE(fast);
            std::vector<T> y1(n), dx1(n), y2(n), dx2(n);
            if (fast) {
                kernels::gelu_forward(x.data(), y1.data(), n), kernels::gelu_backward(x.data(), dy.data(), dx1.data(), n);
                kernels::gelu_forward_backward(x.data(), dy.data(), y2.data(), dx2.data(), n);
            } else {
                kernels::reference::gelu_forward(x.data(), y1.data(), n), kernels::reference::gelu_backward(x.data(), dy.data(), dx1.data(), n);
                kernels::reference::gelu_forward_backward(x.data(), dy.data(), y2.data(), dx2.data(), n);
            }
            check_close(y2, y1, 0);
            check_close(dx2, dx1, 0);
        }

        kernels::tanh_forward(x.data(), ya.data(), n);
        kernels::reference::tanh_forward(x.data(), yb.data(), n);
        check_close(ya, yb, tol<T>());
        kernels::tanh_backward(yb.data(), dy.data(), a.data(), n);
        kernels::reference::tanh_backward(yb.data(), dy.data(), b.data(), n);
        check_close(a, b, tol<T>());

        kernels::sigmoid_forward(x.data(), ya.data(), n);
        kernels::reference::sigmoid_forward(x.data(), yb.data(), n);
        check_close(ya, yb, tol<T>());
        kernels::sigmoid_backward(yb.data(), dy.data(), a.data(), n);
        kernels::reference::sigmoid_backward(yb.data(), dy.data(), b.data(), n);
        check_close(a, b, tol<T>());
    }
}

TEST_CASE_TEMPLATE("kernels: argmax_step, fast path equals the reference, ties keep the first and a NaN wins", T, float, double)
{
    for (std::size_t n : lengths) {
        CAPTURE(n);
        auto x = random_vector<T>(n, 300 + n), best0 = random_vector<T>(n, 400 + n);
        std::vector<std::uint32_t> arg0(n);
        for (std::size_t i = 0; i < n; ++i) {
            arg0[i] = std::uint32_t(7 * i);
            if (i % 5 == 1) x[i] = best0[i];                                   // a tie: the earlier argmax stays
            if (i % 7 == 2) x[i] = std::numeric_limits<T>::quiet_NaN();        // a NaN takes the place
            if (i % 11 == 3) best0[i] = std::numeric_limits<T>::quiet_NaN();   // and, once there, stays
        }
        std::vector<T> a = best0, b = best0;
        std::vector<std::uint32_t> ia = arg0, ib = arg0;
        kernels::argmax_step(x.data(), 1000, a.data(), ia.data(), n);
        kernels::reference::argmax_step(x.data(), 1000, b.data(), ib.data(), n);
        CHECK(ia == ib);
        for (std::size_t i = 0; i < n; ++i) {
            CAPTURE(i);
            const bool nan_best = best0[i] != best0[i], nan_x = x[i] != x[i];
            const bool take = nan_x || (!nan_best && x[i] > best0[i]);  // the rule, stated plainly
            CHECK(ib[i] == (take ? 1000 + std::uint32_t(i) : arg0[i]));
            CHECK(((a[i] != a[i]) == (b[i] != b[i])));
            if (a[i] == a[i]) CHECK(a[i] == b[i]);
        }
    }
}

TEST_CASE("kernels: reference activations match hand-computed values")
{
    // gelu(1) = 0.5 (1 + erf(1/sqrt 2)) = 0.841344746..., gelu'(1) = Phi(1) + phi(1) = 0.841344746 + 0.241970725
    const double x[] = {-2.0, 0.0, 1.0};
    const double dy[] = {1.0, 1.0, 1.0};
    double y[3], dx[3];
    kernels::gelu_forward(x, y, 3);
    CHECK(y[0] == doctest::Approx(-2.0 * 0.022750131948179).epsilon(1e-12));
    CHECK(y[1] == 0.0);
    CHECK(y[2] == doctest::Approx(0.841344746068543).epsilon(1e-12));
    kernels::gelu_backward(x, dy, dx, 3);
    CHECK(dx[1] == doctest::Approx(0.5).epsilon(1e-12));
    CHECK(dx[2] == doctest::Approx(0.841344746068543 + 0.241970724519143).epsilon(1e-12));

    kernels::sigmoid_forward(x, y, 3);
    CHECK(y[1] == 0.5);
    CHECK(y[2] == doctest::Approx(1.0 / (1.0 + std::exp(-1.0))).epsilon(1e-14));
    kernels::relu_forward(x, y, 3);
    CHECK(y[0] == 0.0);
    CHECK(y[2] == 1.0);
    kernels::relu_backward(x, dy, dx, 3);
    CHECK(dx[0] == 0.0);
    CHECK(dx[1] == 0.0);  // the gradient at 0 is 0, as PyTorch
    CHECK(dx[2] == 1.0);

    // Extremes stay finite: sigmoid saturates, tanh saturates, NaN passes through ReLU (torch.relu).
    const float big[] = {-100.f, 100.f, std::nanf("")};
    float out[3];
    kernels::sigmoid_forward(big, out, 2);
    CHECK(out[0] == 0.f);
    CHECK(out[1] == 1.f);
    kernels::tanh_forward(big, out, 2);
    CHECK(out[0] == -1.f);
    CHECK(out[1] == 1.f);
    kernels::relu_forward(big, out, 3);
    CHECK(std::isnan(out[2]));
}

TEST_CASE_TEMPLATE("kernels: axpy, scale, add, mul, mul_add, sum", T, float, double)
{
    for (std::size_t n : lengths) {
        CAPTURE(n);
        const auto x = random_vector<T>(n, 3 + n);
        const auto z = random_vector<T>(n, 5 + n);
        const auto s = random_vector<T>(n, 7 + n);
        std::vector<T> a = z, b = z;
        kernels::axpy(T(0.75), x.data(), a.data(), n);
        kernels::reference::axpy(T(0.75), x.data(), b.data(), n);
        check_close(a, b, tol<T>());  // either side may fuse the multiply-add (-march=native)
        for (std::size_t i = 0; i < n; ++i) CHECK(double(b[i]) == doctest::Approx(double(z[i]) + 0.75 * double(x[i])).epsilon(tol<T>()));

        kernels::scale(T(-1.5), x.data(), a.data(), n);
        kernels::reference::scale(T(-1.5), x.data(), b.data(), n);
        check_close(a, b, 0);
        a = x;
        kernels::scale(T(2), a.data(), a.data(), n);  // in place
        for (std::size_t i = 0; i < n; ++i) CHECK(a[i] == T(2) * x[i]);

        kernels::add(x.data(), z.data(), a.data(), n);
        kernels::reference::add(x.data(), z.data(), b.data(), n);
        check_close(a, b, 0);

        kernels::mul(x.data(), z.data(), a.data(), n);
        kernels::reference::mul(x.data(), z.data(), b.data(), n);
        check_close(a, b, 0);
        for (std::size_t i = 0; i < n; ++i) CHECK(b[i] == x[i] * z[i]);

        kernels::mul_add(x.data(), s.data(), z.data(), a.data(), n);
        kernels::reference::mul_add(x.data(), s.data(), z.data(), b.data(), n);
        check_close(a, b, tol<T>());  // the fast path may fuse the multiply-add

        double exact = 0;
        for (auto v : x) exact += double(v);
        CHECK(std::abs(double(kernels::sum(x.data(), n)) - exact) <= 8 * tol<T>() * (1 + double(n)));
        CHECK(std::abs(double(kernels::reference::sum(x.data(), n)) - exact) <= 8 * tol<T>() * (1 + double(n)));
    }
}

TEST_CASE_TEMPLATE("kernels: LayerNorm rows, fast path equals the reference and a hand computation", T, float, double)
{
    for (std::size_t n : lengths) {
        if (n == 0) continue;
        CAPTURE(n);
        const auto x = random_vector<T>(n, 11 + n, -3, 5);
        const auto w = random_vector<T>(n, 13 + n, 0.5, 1.5);
        const auto b = random_vector<T>(n, 17 + n);
        const auto dy = random_vector<T>(n, 19 + n);
        std::vector<T> ya(n), yb(n);
        const auto sa = kernels::layer_norm_row_forward(x.data(), w.data(), b.data(), ya.data(), n, T(1e-5));
        const auto sb = kernels::reference::layer_norm_row_forward(x.data(), w.data(), b.data(), yb.data(), n, T(1e-5));
        check_close(ya, yb, 4 * tol<T>());
        CHECK(double(sa.mean) == doctest::Approx(double(sb.mean)).epsilon(4 * tol<T>()));
        CHECK(double(sa.rstd) == doctest::Approx(double(sb.rstd)).epsilon(4 * tol<T>()));

        // In double, straight from the definition.
        double mean = 0, var = 0;
        for (auto v : x) mean += double(v);
        mean /= double(n);
        for (auto v : x) var += (double(v) - mean) * (double(v) - mean);
        var /= double(n);
        const double rstd = 1 / std::sqrt(var + 1e-5);
        for (std::size_t i = 0; i < n; ++i)
            CHECK(double(yb[i]) == doctest::Approx((double(x[i]) - mean) * rstd * double(w[i]) + double(b[i])).epsilon(8 * tol<T>()));

        std::vector<T> dxa(n), dxb(n), dwa(n, T(1)), dwb(n, T(1)), dba(n, T(2)), dbb(n, T(2));
        kernels::layer_norm_row_backward(x.data(), dy.data(), w.data(), sb, dxa.data(), dwa.data(), dba.data(), n);
        kernels::reference::layer_norm_row_backward(x.data(), dy.data(), w.data(), sb, dxb.data(), dwb.data(), dbb.data(), n);
        check_close(dxa, dxb, 16 * tol<T>());
        check_close(dwa, dwb, 4 * tol<T>());
        check_close(dba, dbb, 0);
        for (std::size_t i = 0; i < n; ++i) CHECK(dbb[i] == T(2) + dy[i]);  // accumulated, not overwritten
    }
}

TEST_CASE("kernels: for_blocks covers [0, n) once, in blocks of the grain")
{
    ThreadPool pool(2);
    for (std::size_t n : {0u, 1u, 99u, 100u, 101u, 1000u}) {
        std::vector<int> hits(n, 0);
        kernels::for_blocks(&pool, n, 100, [&](std::size_t b, std::size_t e) {  // no CHECK on workers
            for (std::size_t i = b; i < e; ++i) ++hits[i];
        });
        for (int h : hits) CHECK(h == 1);
    }
}

TEST_CASE("kernels: for_chunks covers [0, n) once, chunk_count chunks in order")
{
    ThreadPool pool(2);
    CHECK(kernels::chunk_count(nullptr, 1000, 10) == 1);
    CHECK(kernels::chunk_count(&pool, 1000, 10) == 2);
    CHECK(kernels::chunk_count(&pool, 15, 10) == 2);
    CHECK(kernels::chunk_count(&pool, 10, 10) == 1);
    CHECK(kernels::chunk_count(&pool, 0, 10) == 1);
    for (std::size_t n : {0u, 1u, 7u, 1000u}) {
        const std::size_t chunks = kernels::chunk_count(&pool, n, 3);
        std::vector<int> hits(n, 0);
        std::vector<std::size_t> first(chunks, n + 1);
        kernels::for_chunks(&pool, n, chunks, [&](std::size_t c, std::size_t b, std::size_t e) {
            first[c] = b;
            for (std::size_t i = b; i < e; ++i) ++hits[i];
        });
        for (int h : hits) CHECK(h == 1);
        for (std::size_t c = 0; c < chunks; ++c) CHECK(first[c] == c * n / chunks);
    }
}
