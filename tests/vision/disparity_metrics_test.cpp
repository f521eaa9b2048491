#include "parallax/vision/disparity_metrics.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

using namespace parallax::vision;

namespace {
constexpr float hole = -1.f;

// One image from rows written out by hand.
Image<float> rows(const std::vector<std::vector<float>>& r)
{
    Image<float> im(r.empty() ? 0 : r[0].size(), r.size(), 1);
    for (std::size_t y = 0; y < r.size(); ++y)
        for (std::size_t x = 0; x < r[y].size(); ++x) im(y, x) = r[y][x];
    return im;
}

// Exact comparison (the fill copies values, it computes none); holes compare as "both invalid".
void check_rows(const Image<float>& im, const std::vector<std::vector<float>>& expected)
{
    REQUIRE(im.height() == expected.size());
    for (std::size_t y = 0; y < expected.size(); ++y) {
        REQUIRE(im.width() == expected[y].size());
        for (std::size_t x = 0; x < expected[y].size(); ++x) {
            INFO("y " << y << " x " << x << " got " << im(y, x) << " expected " << expected[y][x]);
            if (expected[y][x] < 0)
                CHECK_FALSE(im(y, x) >= 0);
            else
                CHECK(im(y, x) == expected[y][x]);
        }
    }
}
}  // namespace

TEST_CASE("bad_pixel_rates: hand-computed row, holes count as bad")
{
    // gt x0..x4 = 10, x5 unknown; est errors 0.5, -, -, 2, 20 (x5 not counted).
    const auto gt = rows({{10, 10, 10, 10, 10, -1}});
    const auto est = rows({{10.5f, hole, hole, 12, 30, hole}});
    const auto r = bad_pixel_rates(gt.view(), est.view());
    CHECK(r.pixels == 5);
    CHECK(r.bad1 == doctest::Approx(4.0 / 5));  // 2 holes + errors 2 and 20
    CHECK(r.bad3 == doctest::Approx(3.0 / 5));  // 2 holes + error 20
    CHECK(r.density == doctest::Approx(3.0 / 5));
    CHECK(r.mean_abs_error == doctest::Approx((0.5 + 2 + 20) / 3));
}

TEST_CASE("interpolate_background: a row without holes is unchanged")
{
    auto im = rows({{3, 0, 7.25f, 1}});
    interpolate_background(im.view());
    check_rows(im, {{3, 0, 7.25f, 1}});
}

TEST_CASE("interpolate_background: an interior run takes the smaller bounding disparity")
{
    // Row 0: the left bound is the smaller; row 1: the right one for the first run, the left one for the second.
    auto im = rows({{3, hole, hole, 5, 2, 8}, {9, hole, 4, hole, hole, 4.5f}});
    interpolate_background(im.view());
    check_rows(im, {{3, 3, 3, 5, 2, 8}, {9, 4, 4, 4, 4, 4.5f}});
}

TEST_CASE("interpolate_background: runs at the row ends take their one neighbour")
{
    auto im = rows({{hole, hole, 4, hole, 6, hole}, {hole, 2, hole, hole, hole, hole}});
    interpolate_background(im.view());
    check_rows(im, {{4, 4, 4, 4, 6, 6}, {2, 2, 2, 2, 2, 2}});
}

TEST_CASE("interpolate_background: empty rows copy the nearest non-empty row outwards only")
{
    // Rows 0 and 4 lie outside the first/last non-empty rows (1, 3) and copy them, after those are
    // filled along the row; row 2 lies between two and stays empty, as in the KITTI devkit.
    auto im = rows({{hole, hole, hole}, {hole, 5, 7}, {hole, hole, hole}, {1, hole, 2}, {hole, hole, hole}});
    interpolate_background(im.view());
    check_rows(im, {{5, 5, 7}, {5, 5, 7}, {hole, hole, hole}, {1, 1, 2}, {1, 1, 2}});
}

TEST_CASE("interpolate_background: an image without any disparity stays empty; NaN is a hole")
{
    auto empty = rows({{hole, hole}, {hole, hole}});
    interpolate_background(empty.view());
    check_rows(empty, {{hole, hole}, {hole, hole}});

    const float nan = std::numeric_limits<float>::quiet_NaN();
    auto im = rows({{6, nan, 8, -3}});
    interpolate_background(im.view());
    check_rows(im, {{6, 6, 8, 8}});
}

TEST_CASE("interpolate_background: a cropped view fills only inside the crop")
{
    // The crop is columns 1..3 of the middle row; its left hole must not see the 1 at column 0.
    auto im = rows({{9, 9, 9, 9, 9}, {1, hole, 6, hole, 9}, {9, 9, 9, 9, 9}});
    interpolate_background(im.view().crop(1, 1, 3, 1));
    check_rows(im, {{9, 9, 9, 9, 9}, {1, 6, 6, 6, 9}, {9, 9, 9, 9, 9}});
}

TEST_CASE("bad_pixel_rates_interpolated: KITTI protocol on a hand-computed row")
{
    const auto gt = rows({{10, 10, 10, 10, 10, -1}});
    const auto est = rows({{10.5f, hole, hole, 12, 30, hole}});
    // Filled: 10.5, 10.5, 10.5, 12, 30, 30 -> errors 0.5, 0.5, 0.5, 2, 20 on the five gt pixels.
    const auto r = bad_pixel_rates_interpolated(gt.view(), est.view());
    CHECK(r.pixels == 5);
    CHECK(r.bad1 == doctest::Approx(2.0 / 5));
    CHECK(r.bad3 == doctest::Approx(1.0 / 5));
    CHECK(r.density == doctest::Approx(3.0 / 5));  // of the estimate before the fill
    CHECK(r.mean_abs_error == doctest::Approx((0.5 + 0.5 + 0.5 + 2 + 20) / 5));
    CHECK_FALSE(est(0, 1) >= 0);  // the input is not filled

    // x_from = 1: the fill still sees column 0, so columns 1, 2 take 10.5 (not 12, as a fill of
    // the cropped row would give): errors 0.5, 0.5, 2, 20.
    const auto c = bad_pixel_rates_interpolated(gt.view(), est.view(), 1);
    CHECK(c.pixels == 4);
    CHECK(c.bad1 == doctest::Approx(2.0 / 4));
    CHECK(c.bad3 == doctest::Approx(1.0 / 4));
    CHECK(c.density == doctest::Approx(2.0 / 4));
}

TEST_CASE("bad_pixel_rates_interpolated: a hole left after the fill counts as bad")
{
    // Row 1 has no disparity and lies between two non-empty rows, so it stays a hole.
    const auto gt = rows({{4, 4}, {4, 4}, {4, 4}});
    const auto est = rows({{4, 4}, {hole, hole}, {4, hole}});
    const auto r = bad_pixel_rates_interpolated(gt.view(), est.view());
    CHECK(r.pixels == 6);
    CHECK(r.bad1 == doctest::Approx(2.0 / 6));
    CHECK(r.bad3 == doctest::Approx(2.0 / 6));
    CHECK(r.density == doctest::Approx(3.0 / 6));
    CHECK(r.mean_abs_error == doctest::Approx(0.0));
}

TEST_CASE("mask_right_occlusions: background hidden behind a nearer box is marked unknown")
{
    // Background at d = 1, a box at d = 4 over x = 5..7: in the right view the box covers 1..3 and
    // hides the background points landing on 2 and 3 (x = 3, 4); x = 2 lands on the box's edge pixel.
    auto gt = rows({{1, 1, 1, 1, 1, 4, 4, 4, 1, 1}});
    mask_right_occlusions(gt.view());
    check_rows(gt, {{1, 1, 1, hole, hole, 4, 4, 4, 1, 1}});
    auto strict = rows({{1, 1, 1, 1, 1, 4, 4, 4, 1, 1}});
    mask_right_occlusions(strict.view(), 0.f);
    check_rows(strict, {{1, 1, 1, hole, hole, 4, 4, 4, 1, 1}});  // x = 2 ties with the edge: not strictly behind
    // A slope the right view sees (x - d increasing) and unknown pixels (sky) hide nothing; a surface
    // turned away from the right camera (x - d falling by more than the tolerance) is hidden.
    auto slope = rows({{0, 0.9f, 1.8f, 2.7f, hole, 2.f, hole}});
    mask_right_occlusions(slope.view(), 0.f);
    check_rows(slope, {{0, 0.9f, 1.8f, 2.7f, hole, 2.f, hole}});
    auto away = rows({{5, 6.2f, 7.4f, 8.6f}});  // x - d: -5, -5.2, -5.4, -5.6
    mask_right_occlusions(away.view());
    check_rows(away, {{hole, 6.2f, 7.4f, 8.6f}});
}
