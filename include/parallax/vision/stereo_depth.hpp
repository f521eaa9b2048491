// parallax/vision/stereo_depth.hpp: from two disparity maps to one depth map (SPEC §3.2, Decision 9).
//
// The thesis matches in both directions because each leaves a border of num_disparities columns
// empty (the left view's on the left, the right view's on the right), then averages where both have a
// value and takes whichever has one elsewhere. Disparity d (px) becomes depth f B / d with the focal
// length of the working width (fx_native * width / native_width).
//   auto disp = merge_two_way(sgm.match(l, r, &pool).view(), sgm.match_right(l, r, &pool).view());
//   auto depth = disparity_to_depth(disp.view(), fx, 0.54f);   // holes: vision::interpolate_background
#pragma once

#include "parallax/config.hpp"
#include "parallax/vision/image.hpp"
#include "parallax/vision/sgm.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace parallax::vision {

enum class TwoWayMerge {
    as_is,        // the thesis code: the right view's map is read in left coordinates unchanged
    reprojected,  // each right pixel xr with disparity d is moved to left pixel xr + d (nearest wins)
};

// Per pixel: the mean where both maps have a disparity, the one that has one elsewhere.
inline Image<float> merge_two_way(ImageView<const float> left_disp, ImageView<const float> right_disp, TwoWayMerge mode = TwoWayMerge::as_is)
{
    PARALLAX_ASSERT(left_disp.width == right_disp.width && left_disp.height == right_disp.height && left_disp.channels == 1 && right_disp.channels == 1,
                    "parallax::vision::merge_two_way: both disparity maps must be (H, W) of the same size");
    const std::size_t w = left_disp.width, h = left_disp.height;
    Image<float> r(w, h, 1, invalid_disparity);
    if (mode == TwoWayMerge::reprojected) {
        for (std::size_t y = 0; y < h; ++y)
            for (std::size_t xr = 0; xr < w; ++xr) {
                const float d = right_disp(y, xr);
                if (!valid_disparity(d)) continue;
                const long x = long(xr) + std::lround(d);
                if (x >= 0 && x < long(w) && d > r(y, std::size_t(x))) r(y, std::size_t(x)) = d;
            }
    } else {
        for (std::size_t y = 0; y < h; ++y)
            for (std::size_t x = 0; x < w; ++x) r(y, x) = right_disp(y, x);
    }
    for (std::size_t y = 0; y < h; ++y)
        for (std::size_t x = 0; x < w; ++x) {
            const float a = left_disp(y, x), b = r(y, x);
            r(y, x) = valid_disparity(a) && valid_disparity(b) ? 0.5f * (a + b) : valid_disparity(a) ? a : b;
        }
    return r;
}

// depth = focal_px * baseline_m / d. Pixels without a disparity, or with d <= 0, get 0 (no depth).
inline Image<float> disparity_to_depth(ImageView<const float> disp, float focal_px, float baseline_m)
{
    PARALLAX_ASSERT(focal_px > 0 && baseline_m > 0, "parallax::vision::disparity_to_depth: focal length and baseline must be positive");
    Image<float> depth(disp.width, disp.height, 1, 0.f);
    for (std::size_t y = 0; y < disp.height; ++y)
        for (std::size_t x = 0; x < disp.width; ++x) {
            const float d = disp(y, x);
            if (d > 0) depth(y, x) = focal_px * baseline_m / d;
        }
    return depth;
}

// The focal length at a working width: a 1242 px KITTI frame resized to 320 px keeps fx * 320 / 1242
// (the thesis code used (320 - 32) / 1242, 10 % short: SPEC §6 item 8).
inline float scaled_focal(float fx_native, std::size_t native_width, std::size_t width)
{
    return fx_native * float(width) / float(native_width);
}

}  // namespace parallax::vision
