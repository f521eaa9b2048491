// parallax/vision/depth_eval.hpp: depth of a left image from a stereo pair, the way Table II gets it.
//
// Both views are resized to the matching size (bilinear), turned grey (OpenCV's weights), matched in
// both directions with SGM, merged (SPEC §3.2), holes filled from the background side, converted to
// depth with the focal length of the matching width (Decision 9) and resized bilinearly to the
// ground truth's size. The right view may be a real image or a network's prediction.
//   parallax::vision::StereoDepth sd({.sgm = {.num_disparities = 64}});
//   auto depth = sd.depth(left.view(), right.view(), fx, baseline, gt.width(), gt.height(), &pool);
#pragma once

#include "parallax/core/thread_pool.hpp"
#include "parallax/vision/color.hpp"
#include "parallax/vision/disparity_metrics.hpp"
#include "parallax/vision/image.hpp"
#include "parallax/vision/resize.hpp"
#include "parallax/vision/sgm.hpp"
#include "parallax/vision/stereo_depth.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace parallax::vision {

struct StereoDepthOptions {
    SgmOptions sgm{};
    TwoWayMerge merge = TwoWayMerge::as_is;
    std::size_t match_width = 0, match_height = 0;  // 0: match at the images' own size
    bool fill_holes = true;                         // else unmatched pixels get no depth (count as 1e-3 m)
};

// Bilinear resize of an 8-bit image through float, rounding back to 8 bits.
inline Image<std::uint8_t> resize_u8(ImageView<const std::uint8_t> src, std::size_t width, std::size_t height)
{
    if (src.width == width && src.height == height) return Image<std::uint8_t>(src);
    Image<float> f(src.width, src.height, src.channels);
    for (std::size_t y = 0; y < src.height; ++y)
        for (std::size_t i = 0; i < src.width * src.channels; ++i) f.data()[y * src.width * src.channels + i] = float(src.row(y)[i]);
    const Image<float> r = resize_bilinear(f.view(), width, height);
    Image<std::uint8_t> out(width, height, src.channels);
    for (std::size_t i = 0; i < r.size(); ++i) out.data()[i] = std::uint8_t(std::clamp(std::lround(r.data()[i]), 0l, 255l));
    return out;
}

class StereoDepth {
public:
    explicit StereoDepth(const StereoDepthOptions& opt = {}) : opt_(opt), sgm_(opt.sgm) {}
    const StereoDepthOptions& options() const noexcept { return opt_; }

    // left, right: RGB8 or grey of the same size; fx_native: focal length (px) at that size;
    // baseline in metres. Returns (out_height, out_width) depth in metres (0 where none).
    Image<float> depth(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, double fx_native, double baseline,
                       std::size_t out_width, std::size_t out_height, ThreadPool* pool = nullptr)
    {
        PARALLAX_ASSERT(left.width == right.width && left.height == right.height && left.channels == right.channels,
                        "parallax::vision::StereoDepth: both views must have the same size and channels (resize the prediction first)");
        const std::size_t mw = opt_.match_width ? opt_.match_width : left.width, mh = opt_.match_height ? opt_.match_height : left.height;
        auto grey = [&](ImageView<const std::uint8_t> v) {
            Image<std::uint8_t> r = resize_u8(v, mw, mh);
            return r.channels() == 3 ? rgb_to_grey(r.view()) : r;
        };
        const Image<std::uint8_t> gl = grey(left), gr = grey(right);
        const Image<float> dl = sgm_.match(gl.view(), gr.view(), pool);
        const Image<float> dr = sgm_.match_right(gl.view(), gr.view(), pool);
        Image<float> disp = merge_two_way(dl.view(), dr.view(), opt_.merge);
        if (opt_.fill_holes) interpolate_background(disp.view());
        const float f = scaled_focal(float(fx_native), left.width, mw);
        const Image<float> z = disparity_to_depth(disp.view(), f, float(baseline));
        if (z.width() == out_width && z.height() == out_height) return z;
        return resize_bilinear(z.view(), out_width, out_height);
    }

private:
    StereoDepthOptions opt_;
    StereoSgm sgm_;
};

}  // namespace parallax::vision
