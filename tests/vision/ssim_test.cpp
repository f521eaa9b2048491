#include "parallax/vision/ssim.hpp"

#include "golden_images.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax::vision;

TEST_CASE("ssim: the Gaussian window is torchmetrics' 11 taps")
{
    const auto g = gaussian_taps(1.5);
    REQUIRE(g.size() == 11);
    double sum = 0;
    for (double v : g) sum += v;
    CHECK(sum == doctest::Approx(1.0));
    CHECK(g[5] / g[4] == doctest::Approx(std::exp(0.5 / 2.25)));
}

TEST_CASE("ssim: identical images give 1, a constant offset is hand-computable")
{
    Image<float> t(13, 12, 1);
    for (std::size_t i = 0; i < t.size(); ++i) t.data()[i] = float(i % 7) / 7.f;
    CHECK(ssim(t, t) == doctest::Approx(1.0));
    // p = t + 0.1: variances and covariance unchanged, so SSIM = (2 mu (mu + .1) + c1) / (mu^2 + (mu + .1)^2 + c1)
    // per window; with a fixed range and a constant image the window mean is the constant.
    Image<float> a(11, 11, 1, 0.4f), b(11, 11, 1, 0.5f);
    SsimOptions o;
    o.data_range = 1.0;
    const double c1 = 1e-4;
    CHECK(ssim(b, a, o) == doctest::Approx((2 * 0.4 * 0.5 + c1) / (0.16 + 0.25 + c1)).epsilon(1e-6));
}

TEST_CASE("ssim: matches torchmetrics 0.11.4 and scikit-image golden values")
{
    const auto cases = load_golden_image_cases();
    REQUIRE(cases.size() == 3);
    for (const auto& c : cases) {
        INFO(c.name);
        CHECK(ssim(c.pred, c.target) == doctest::Approx(c.ssim).epsilon(2e-6));
    }
}

TEST_CASE("ssim: images smaller than the window are refused")
{
    Image<float> a(10, 20, 1), b(10, 20, 1);
    CHECK_THROWS_AS(ssim(a, b), parallax::Error);
}
