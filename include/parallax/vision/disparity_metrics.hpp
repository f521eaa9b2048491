// parallax/vision/disparity_metrics.hpp: bad-pixel rates of a disparity map against ground truth
// (Middlebury / KITTI style: a pixel is bad when |d - gt| > threshold, or when no disparity was found).
//
// Input: (H, W) ground truth and estimate; ground-truth pixels with gt < 0 (occluded, unknown) and
// columns x < x_from (the border a matcher cannot reach) are not counted.
//   auto r = parallax::vision::bad_pixel_rates(gt.view(), disp.view(), 64);
//   r.bad1, r.bad3 (fractions), r.density (fraction with a disparity), r.mean_abs_error (px, matched only)
//
// The KITTI stereo benchmark (2012 and 2015 devkits) does not count holes as bad outright: it fills
// them first by background interpolation and scores the filled map over all ground-truth pixels,
// reporting the density of the unfilled one beside it. The same here, on absolute thresholds (the
// 2015 devkit's D1 also requires the error to exceed 5 % of gt; that variant is not provided):
//   auto k = parallax::vision::bad_pixel_rates_interpolated(gt.view(), disp.view(), 64);
//   interpolate_background(disp.view());   // the fill alone, in place
// Ground truth made from a depth map (rendered pairs) also holds points the right view does not see;
// mask_right_occlusions(gt.view()) marks them unknown, as synthetic_stereo.hpp's ground truth is.
#pragma once

#include "parallax/config.hpp"
#include "parallax/vision/image.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

namespace parallax::vision {

struct BadPixelRates {
    double bad1 = 0, bad3 = 0;   // |error| > 1 px and > 3 px, unmatched pixels counted as bad
    double density = 0;          // matched pixels / counted pixels
    double mean_abs_error = 0;   // over matched pixels
    std::size_t pixels = 0;
};

inline BadPixelRates bad_pixel_rates(ImageView<const float> gt, ImageView<const float> est, std::size_t x_from = 0)
{
    PARALLAX_ASSERT(gt.width == est.width && gt.height == est.height, "parallax::vision::bad_pixel_rates: images must have the same size");
    BadPixelRates r;
    std::size_t bad1 = 0, bad3 = 0, matched = 0;
    double abs_sum = 0;
    for (std::size_t y = 0; y < gt.height; ++y)
        for (std::size_t x = x_from; x < gt.width; ++x) {
            const float g = gt(y, x);
            if (!(g >= 0)) continue;
            ++r.pixels;
            const float e = est(y, x);
            if (!(e >= 0)) {
                ++bad1, ++bad3;
                continue;
            }
            ++matched;
            const double err = std::abs(double(e) - double(g));
            abs_sum += err;
            bad1 += err > 1;
            bad3 += err > 3;
        }
    if (r.pixels == 0) return r;
    r.bad1 = double(bad1) / double(r.pixels);
    r.bad3 = double(bad3) / double(r.pixels);
    r.density = double(matched) / double(r.pixels);
    r.mean_abs_error = matched ? abs_sum / double(matched) : 0;
    return r;
}

// Marks unknown (-1) the left-view ground-truth pixels that are occluded in the right view. Point x
// with disparity d lands on right pixel x - d; a point x' > x that lands further left (x' - d' <
// x - d - tolerance) must be nearer and hides it (the right camera looks from +x). One right-to-left
// pass per row with the running minimum of x' - d'. Unknown pixels (sky) hide nothing. A point within
// `tolerance` pixels of the occluder's edge counts as seen (the edge pixel mixes both surfaces).
inline void mask_right_occlusions(ImageView<float> gt, float tolerance = 0.5f)
{
    PARALLAX_ASSERT(gt.channels == 1, "parallax::vision::mask_right_occlusions: the disparity map must have one channel");
    for (std::size_t y = 0; y < gt.height; ++y) {
        float* row = gt.row(y);
        float nearest = std::numeric_limits<float>::infinity();  // min over x' > x of x' - d'
        for (std::size_t x = gt.width; x-- > 0;) {
            const float d = row[x];
            if (!(d >= 0)) continue;
            const float at = float(x) - d;
            if (nearest < at - tolerance) row[x] = -1.f;
            nearest = std::min(nearest, at);
        }
    }
}

// Fills every invalid disparity (< 0 or NaN) as the KITTI devkit's interpolateBackground does.
// Along each row, a run of holes takes the smaller of the two disparities bounding it: a hole is more
// often occluded background than foreground, and the smaller disparity is the farther surface. A run
// at the row's end takes its one neighbour. A row without any disparity is left to a second, vertical
// pass that only extrapolates outwards: rows above the first non-empty row copy it, rows below the
// last copy that one, and empty rows between two non-empty ones stay invalid (the devkit's column
// loops stop at the first valid pixel from each end). An image with no disparity stays as it is.
inline void interpolate_background(ImageView<float> disp)
{
    PARALLAX_ASSERT(disp.channels == 1, "parallax::vision::interpolate_background: the disparity map must have one channel");
    auto valid = [](float d) { return d >= 0; };
    std::size_t first_row = disp.height, last_row = 0;
    for (std::size_t y = 0; y < disp.height; ++y) {
        float* row = disp.row(y);
        std::size_t x = 0;
        while (x < disp.width) {
            if (valid(row[x])) {
                ++x;
                continue;
            }
            std::size_t end = x;
            while (end < disp.width && !valid(row[end])) ++end;
            const bool has_left = x > 0, has_right = end < disp.width;
            if (!has_left && !has_right) break;  // empty row: the vertical pass decides
            const float fill = has_left && has_right ? std::min(row[x - 1], row[end]) : has_left ? row[x - 1] : row[end];
            std::fill(row + x, row + end, fill);
            x = end;
        }
        // After the row pass a row is either full or still empty, so the devkit's per-column
        // extrapolation is a copy of whole rows.
        if (disp.width > 0 && valid(row[0])) {
            first_row = std::min(first_row, y);
            last_row = y;
        }
    }
    if (first_row == disp.height) return;
    for (std::size_t y = 0; y < first_row; ++y) std::copy(disp.row(first_row), disp.row(first_row) + disp.width, disp.row(y));
    for (std::size_t y = last_row + 1; y < disp.height; ++y) std::copy(disp.row(last_row), disp.row(last_row) + disp.width, disp.row(y));
}

// bad_pixel_rates under the KITTI protocol: bad1, bad3 and mean_abs_error are those of the estimate
// after interpolate_background (a copy; `est` is not changed), over all counted ground-truth pixels;
// a pixel still invalid after the fill counts as bad and is left out of mean_abs_error. density is
// that of the estimate before the fill, as KITTI reports it. The fill runs over whole rows, columns
// x < x_from included, so holes next to that border take the values the matcher found there.
inline BadPixelRates bad_pixel_rates_interpolated(ImageView<const float> gt, ImageView<const float> est, std::size_t x_from = 0)
{
    PARALLAX_ASSERT(gt.width == est.width && gt.height == est.height, "parallax::vision::bad_pixel_rates_interpolated: images must have the same size");
    Image<float> filled(est);
    interpolate_background(filled.view());
    BadPixelRates r = bad_pixel_rates(gt, filled.view(), x_from);
    r.density = bad_pixel_rates(gt, est, x_from).density;
    return r;
}

}  // namespace parallax::vision
