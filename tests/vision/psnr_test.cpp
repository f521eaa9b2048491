#include "parallax/vision/psnr.hpp"

#include "golden_images.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax::vision;

TEST_CASE("psnr: hand-computed values")
{
    Image<float> t(4, 2, 1), p(4, 2, 1);
    for (std::size_t i = 0; i < 8; ++i) t.data()[i] = 0.5f, p.data()[i] = 0.6f;
    t.data()[3] = 0.8f, p.data()[3] = 0.9f;
    // MSE 0.01; range = max(target) = 0.8 (the torchmetrics state starts at 0).
    CHECK(psnr(p, t) == doctest::Approx(10 * std::log10(0.64 / 0.01)).epsilon(1e-6));
    CHECK(psnr(p, t, 1.0) == doctest::Approx(20.0).epsilon(1e-6));
    CHECK(std::isinf(psnr(t, t)));
}

TEST_CASE("psnr: matches torchmetrics 0.11.4 and scikit-image golden values")
{
    const auto cases = load_golden_image_cases();
    REQUIRE(cases.size() == 3);
    for (const auto& c : cases) {
        INFO(c.name);
        CHECK(psnr(c.pred, c.target) == doctest::Approx(c.psnr).epsilon(1e-6));
    }
}

TEST_CASE("psnr: on a Tensor sample through view_of")
{
    parallax::Tensor<parallax::Shape<3, 2, 1>> a(2), b(2);
    a.fill(0.25f);
    b.fill(0.75f);
    b(1, 0, 0, 0) = 1.0f;
    // sample 1: range 1, MSE (0.75^2 + 5 * 0.5^2) / 6
    CHECK(psnr(view_of(a, 1), view_of(std::as_const(b), 1)) == doctest::Approx(10 * std::log10(6 / (0.5625 + 1.25))).epsilon(1e-6));
}

TEST_CASE("psnr: mismatched images are refused")
{
    Image<float> a(4, 4, 3), b(4, 4, 1);
    CHECK_THROWS_AS(psnr(a, b), parallax::Error);
}
