#include "parallax/vision/stereo_depth.hpp"

#include <doctest/doctest.h>

using namespace parallax::vision;

TEST_CASE("merge_two_way: mean where both match, either one elsewhere (SPEC §3.2)")
{
    Image<float> l(4, 1, 1), r(4, 1, 1);
    const float lv[4] = {invalid_disparity, 2.f, 3.f, invalid_disparity};
    const float rv[4] = {1.f, 4.f, invalid_disparity, invalid_disparity};
    for (std::size_t x = 0; x < 4; ++x) l(0, x) = lv[x], r(0, x) = rv[x];
    const auto m = merge_two_way(l.view(), r.view());
    CHECK(m(0, 0) == 1.f);
    CHECK(m(0, 1) == 3.f);
    CHECK(m(0, 2) == 3.f);
    CHECK(m(0, 3) == invalid_disparity);
}

TEST_CASE("merge_two_way: reprojection moves right pixel xr to xr + d, the nearer wins")
{
    Image<float> l(6, 1, 1, invalid_disparity), r(6, 1, 1, invalid_disparity);
    r(0, 0) = 2.f;  // lands on x = 2
    r(0, 1) = 1.f;  // also lands on x = 2, farther: loses
    r(0, 3) = 2.f;  // lands on x = 5
    l(0, 5) = 3.f;
    const auto m = merge_two_way(l.view(), r.view(), TwoWayMerge::reprojected);
    CHECK(m(0, 2) == 2.f);
    CHECK(m(0, 5) == 2.5f);
    CHECK(m(0, 0) == invalid_disparity);
}

TEST_CASE("disparity_to_depth and the focal length at a working width")
{
    Image<float> d(3, 1, 1);
    d(0, 0) = 10.f, d(0, 1) = invalid_disparity, d(0, 2) = 0.f;
    const float f = scaled_focal(721.5377f, 1242, 320);
    CHECK(f == doctest::Approx(185.9).epsilon(1e-3));
    const auto z = disparity_to_depth(d.view(), f, 0.54f);
    CHECK(z(0, 0) == doctest::Approx(f * 0.54f / 10.f));
    CHECK(z(0, 1) == 0.f);
    CHECK(z(0, 2) == 0.f);
}
