// parallax/vision/disparity_metrics.hpp: bad-pixel rates of a disparity map against ground truth
// (Middlebury / KITTI style: a pixel is bad when |d - gt| > threshold, or when no disparity was found).
//
// Input: (H, W) ground truth and estimate; ground-truth pixels with gt < 0 (occluded, unknown) and
// columns x < x_from (the border a matcher cannot reach) are not counted.
//   auto r = parallax::vision::bad_pixel_rates(gt.view(), disp.view(), 64);
//   r.bad1, r.bad3 (fractions), r.density (fraction with a disparity), r.mean_abs_error (px, matched only)
#pragma once

#include "parallax/config.hpp"
#include "parallax/vision/image.hpp"

#include <cmath>
#include <cstddef>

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

}  // namespace parallax::vision
