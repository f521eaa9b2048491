#include "parallax/rl/orthogonal.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <vector>

using namespace parallax;

namespace {
// max |(W W^T or W^T W) - gain^2 I| over the smaller side.
double orthogonality_error(const std::vector<double>& w, std::size_t rows, std::size_t cols, double gain)
{
    const bool by_rows = rows <= cols;
    const std::size_t k = by_rows ? rows : cols, len = by_rows ? cols : rows;
    double err = 0;
    for (std::size_t i = 0; i < k; ++i)
        for (std::size_t j = 0; j < k; ++j) {
            double s = 0;
            for (std::size_t t = 0; t < len; ++t)
                s += by_rows ? w[i * cols + t] * w[j * cols + t] : w[t * cols + i] * w[t * cols + j];
            err = std::fmax(err, std::abs(s - (i == j ? gain * gain : 0.0)));
        }
    return err;
}
}  // namespace

TEST_CASE("orthogonal_init: gain * an orthogonal matrix, tall, wide and square")
{
    const std::size_t shapes[3][2] = {{64, 3}, {4, 64}, {16, 16}};
    for (const auto& s : shapes) {
        Rng rng(11);
        std::vector<double> w(s[0] * s[1]);
        rl::orthogonal_init(w.data(), s[0], s[1], std::sqrt(2.0), rng);
        CHECK(orthogonality_error(w, s[0], s[1], std::sqrt(2.0)) < 1e-10);
    }
}

TEST_CASE("orthogonal_init: deterministic per seed, different across seeds")
{
    std::vector<float> a(12), b(12), c(12);
    Rng r1(1), r2(1), r3(2);
    rl::orthogonal_init(a.data(), 3, 4, 0.01, r1);
    rl::orthogonal_init(b.data(), 3, 4, 0.01, r2);
    rl::orthogonal_init(c.data(), 3, 4, 0.01, r3);
    CHECK(a == b);
    CHECK(a != c);
}
