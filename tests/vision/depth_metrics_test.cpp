#include "parallax/vision/depth_metrics.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax::vision;

namespace {
DepthEvalOptions no_crop()
{
    DepthEvalOptions o;
    o.crop = DepthCrop::none;
    return o;
}
}  // namespace

TEST_CASE("depth_errors: hand-computed 2x2 case")
{
    // gt = [10, 20, 40, 0(invalid)], pred = [10, 25, 20, 7]: three valid pixels.
    Image<float> gt(2, 2), pred(2, 2);
    gt(0, 0) = 10, gt(0, 1) = 20, gt(1, 0) = 40, gt(1, 1) = 0;
    pred(0, 0) = 10, pred(0, 1) = 25, pred(1, 0) = 20, pred(1, 1) = 7;
    const auto e = depth_errors(gt.view(), pred.view(), no_crop());
    REQUIRE(e.pixels == 3);
    // abs rel: (0 + 5/20 + 20/40) / 3 = 0.25
    CHECK(e.abs_rel == doctest::Approx(0.25));
    // sq rel: (0 + 25/20 + 400/40) / 3 = 11.25 / 3
    CHECK(e.sq_rel == doctest::Approx(11.25 / 3));
    // rmse: sqrt((0 + 25 + 400) / 3)
    CHECK(e.rmse == doctest::Approx(std::sqrt(425.0 / 3)));
    // rmse log: sqrt((0 + ln(0.8)^2 + ln(2)^2) / 3)
    CHECK(e.rmse_log == doctest::Approx(std::sqrt((std::log(0.8) * std::log(0.8) + std::log(2.0) * std::log(2.0)) / 3)));
    // ratios 1, 1.25, 2: strictly below 1.25 only the first; below 1.5625 two; below 1.953 two.
    CHECK(e.a1 == doctest::Approx(1.0 / 3));
    CHECK(e.a2 == doctest::Approx(2.0 / 3));
    CHECK(e.a3 == doctest::Approx(2.0 / 3));
}

TEST_CASE("depth_errors: the 80 m cap and the 1e-3 floor")
{
    Image<float> gt(3, 1), pred(3, 1);
    gt(0, 0) = 50, gt(0, 1) = 85, gt(0, 2) = 2;  // 85 m is past the cap: not counted
    pred(0, 0) = 500, pred(0, 1) = 1, pred(0, 2) = -3;  // 500 -> 80; -3 -> 1e-3
    const auto e = depth_errors(gt.view(), pred.view(), no_crop());
    REQUIRE(e.pixels == 2);
    CHECK(e.abs_rel == doctest::Approx((30.0 / 50 + (2 - 1e-3) / 2) / 2).epsilon(1e-6));
    CHECK(e.a2 == doctest::Approx(0.0));  // 80/50 = 1.6 is past 1.25^2
    CHECK(e.a3 == doctest::Approx(0.5));  // ...but below 1.25^3
}

TEST_CASE("depth_errors: Eigen crop at KITTI size is rows 124..341, cols 44..1196")
{
    const Window w = depth_crop_window(DepthCrop::eigen, 1242, 375);
    CHECK(w.y0 == 124);
    CHECK(w.y1 == 342);
    CHECK(w.x0 == 44);
    CHECK(w.x1 == 1197);
    // Only pixels inside the window count: a wrong pixel just outside changes nothing.
    Image<float> gt(1242, 375, 1, 10.f), pred(1242, 375, 1, 10.f);
    pred(123, 600) = 1000.f;
    pred(342, 600) = 1000.f;
    pred(200, 43) = 1000.f;
    pred(200, 1197) = 1000.f;
    auto e = depth_errors(gt.view(), pred.view());
    CHECK(e.pixels == (342 - 124) * (1197 - 44));
    CHECK(e.abs_rel == 0.0);
    pred(124, 44) = 20.f;
    pred(341, 1196) = 20.f;
    e = depth_errors(gt.view(), pred.view());
    CHECK(e.abs_rel == doctest::Approx(2.0 / double(e.pixels)));
}

TEST_CASE("depth_errors: median scaling and the plain mean over images")
{
    Image<float> gt(4, 1), pred(4, 1);
    for (std::size_t x = 0; x < 4; ++x) gt(0, x) = float(x + 1), pred(0, x) = 0.5f * float(x + 1);
    auto opt = no_crop();
    opt.median_scaling = true;
    const auto e = depth_errors(gt.view(), pred.view(), opt);
    CHECK(e.scale == doctest::Approx(2.0));  // medians 2.5 and 1.25
    CHECK(e.abs_rel == doctest::Approx(0.0));
    CHECK(e.a1 == doctest::Approx(1.0));

    DepthErrorMean mean;
    DepthErrors a, b, empty;
    a.abs_rel = 0.1, a.a1 = 1, a.pixels = 10;
    b.abs_rel = 0.3, b.a1 = 0, b.pixels = 1000;  // more pixels, same weight
    mean.add(a);
    mean.add(b);
    mean.add(empty);  // no valid pixel: skipped
    CHECK(mean.images() == 2);
    CHECK(mean.mean().abs_rel == doctest::Approx(0.2));
    CHECK(mean.mean().a1 == doctest::Approx(0.5));
}

TEST_CASE("depth_errors: mismatched sizes are refused")
{
    Image<float> gt(4, 3), pred(3, 4);
    CHECK_THROWS_AS(depth_errors(gt.view(), pred.view()), parallax::Error);
}
