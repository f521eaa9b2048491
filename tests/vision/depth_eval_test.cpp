#include "parallax/vision/depth_eval.hpp"

#include "parallax/vision/depth_metrics.hpp"
#include "parallax/vision/synthetic_stereo.hpp"

#include <doctest/doctest.h>

using namespace parallax;
using namespace parallax::vision;

TEST_CASE("StereoDepth: depth of a synthetic pair is close to f B / d, also when matched at half size")
{
    Rng rng(9);
    const auto pair = make_synthetic_stereo(192, 96, 40.f, rng);
    const float fx = 100.f, baseline = 0.5f;
    Image<float> gt(192, 96, 1, 0.f);
    for (std::size_t i = 0; i < gt.size(); ++i)
        if (pair.disparity.data()[i] > 0) gt.data()[i] = fx * baseline / pair.disparity.data()[i];
    DepthEvalOptions eval;
    eval.crop = DepthCrop::none;
    auto run = [&](TwoWayMerge merge, bool half) {
        StereoDepthOptions o;
        o.sgm.num_disparities = half ? 24 : 48;
        o.merge = merge;
        if (half) o.match_width = 96, o.match_height = 48;  // the focal length scales with the width
        StereoDepth sd(o);
        return depth_errors(gt.view(), sd.depth(pair.left.view(), pair.right.view(), fx, baseline, 192, 96).view(), eval);
    };
    // The thesis' merge reads the right view's map in left coordinates (SPEC §3.2): it blurs
    // boundaries, so moving each right pixel by its disparity first does markedly better.
    const auto as_is = run(TwoWayMerge::as_is, false), reproj = run(TwoWayMerge::reprojected, false);
    INFO("as is: abs rel " << as_is.abs_rel << " a1 " << as_is.a1 << "; reprojected: abs rel " << reproj.abs_rel << " a1 " << reproj.a1);
    CHECK(as_is.a1 > 0.88);
    CHECK(as_is.abs_rel < 0.15);
    CHECK(reproj.a1 > 0.95);
    CHECK(reproj.abs_rel < 0.06);
    CHECK(reproj.abs_rel < as_is.abs_rel);
    const auto half = run(TwoWayMerge::reprojected, true);
    INFO("half size: abs rel " << half.abs_rel << " a1 " << half.a1);
    CHECK(half.a1 > 0.85);
    CHECK(half.abs_rel < 0.16);
}

TEST_CASE("StereoDepth: views of different sizes are refused")
{
    Image<std::uint8_t> a(100, 20, 3), b(99, 20, 3);
    StereoDepth sd;
    CHECK_THROWS_AS(sd.depth(a.view(), b.view(), 10, 0.5, 100, 20), parallax::Error);
}
