#include "parallax/rl/ground_truth_depth.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <vector>

using namespace parallax;

TEST_CASE("GroundTruthDepth: the nearest depth of each block, over depth_max, sky and beyond read as 1")
{
    rl::GroundTruthDepth<Shape<4, 4, 3>, 2> fx;
    static_assert(decltype(fx)::feature_size == 4);
    static_assert(decltype(fx)::uses_depth && !decltype(fx)::trained_by_rl);
    const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
    // Two samples of 4x4 metres; blocks are (rows 0-1, cols 0-1), (0-1, 2-3), (2-3, 0-1), (2-3, 2-3).
    const std::vector<float> depth = {
        3, 6, inf, inf,    //
        9, 1.5, inf, 45,   //
        12, 12, 60, nan,   //
        12, 12, 29.7f, 30, //
        0, 1, 2, 3,        //
        4, 5, 6, 7,        //
        8, 9, 10, 11,      //
        12, 13, 14, 15,    //
    };
    std::vector<float> out(8, -1.f);
    fx.features_from_depth(depth.data(), 2, out.data());
    CHECK(out[0] == doctest::Approx(1.5 / 30));
    CHECK(out[1] == 1.f);  // sky and 45 m: beyond depth_max
    CHECK(out[2] == doctest::Approx(12.0 / 30));
    CHECK(out[3] == doctest::Approx(29.7 / 30));  // NaN ignored
    CHECK(out[4] == 0.f);
    CHECK(out[5] == doctest::Approx(2.0 / 30));
    CHECK(out[6] == doctest::Approx(8.0 / 30));
    CHECK(out[7] == doctest::Approx(10.0 / 30));
}

TEST_CASE("GroundTruthDepth: without pooling every pixel is a feature")
{
    rl::GroundTruthDepth<Shape<2, 3, 3>> fx;
    fx.depth_max = 10.f;
    static_assert(decltype(fx)::feature_size == 6);
    const std::vector<float> depth = {1, 2, 3, 4, 5, 20};
    std::vector<float> out(6);
    fx.features_from_depth(depth.data(), 1, out.data());
    const std::vector<float> want = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 1.f};
    for (std::size_t i = 0; i < 6; ++i) CHECK(out[i] == doctest::Approx(want[i]));
}
