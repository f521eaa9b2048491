#include "parallax/rl/running_norm.hpp"

#include "parallax/core/random.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <vector>

using namespace parallax;

TEST_CASE("RunningNorm: batched updates equal two-pass statistics (with SB3's 1e-4 prior count)")
{
    constexpr std::size_t dim = 2;
    rl::RunningNorm<dim> norm;
    Rng rng(3);
    std::vector<float> all;
    const std::size_t sizes[3] = {5, 1, 17};
    for (std::size_t n : sizes) {
        std::vector<float> batch(n * dim);
        for (std::size_t i = 0; i < n; ++i) {
            batch[i * dim] = rng.uniform(-3.f, 5.f);
            batch[i * dim + 1] = 100.f + 10.f * rng.normal();
        }
        norm.update(batch.data(), n);
        all.insert(all.end(), batch.begin(), batch.end());
    }
    const std::size_t total = all.size() / dim;
    CHECK(norm.count == doctest::Approx(double(total) + 1e-4));
    for (std::size_t d = 0; d < dim; ++d) {
        double m = 0, m2 = 0;
        for (std::size_t i = 0; i < total; ++i) m += all[i * dim + d];
        m /= double(total);
        for (std::size_t i = 0; i < total; ++i) m2 += (all[i * dim + d] - m) * (all[i * dim + d] - m);
        // Combine with the prior group (count 1e-4, mean 0, var 1) by the pairwise formula.
        const double c0 = 1e-4, n = double(total), nn = c0 + n;
        const double mean = n * m / nn;
        const double var = (c0 * 1.0 + m2 + m * m * c0 * n / nn) / nn;
        CHECK(norm.mean[d] == doctest::Approx(mean).epsilon(1e-9));
        CHECK(norm.var[d] == doctest::Approx(var).epsilon(1e-9));
    }
    const float x[2] = {1.f, 1000.f};
    float y[2];
    norm.normalize(x, y);
    CHECK(y[0] == doctest::Approx((1.0 - norm.mean[0]) / std::sqrt(norm.var[0] + 1e-8)).epsilon(1e-5));
    CHECK(y[1] == doctest::Approx(10.0));  // clipped at +-10
}
