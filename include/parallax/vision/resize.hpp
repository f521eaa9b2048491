// parallax/vision/resize.hpp: image resizing with the exact sampling rules of the reference code.
//
// resize_bilinear is torch.nn.functional.interpolate(mode='bilinear', align_corners=False) (the
// thesis resizes predicted depth to the ground truth's size with it); resize_nearest is
// skimage.transform.resize(order=0) (how the thesis code resizes the ground truth). (H, W, C) images.
//   auto big = parallax::vision::resize_bilinear(depth.view(), 1242, 375);
//   auto small = parallax::vision::resize_nearest(gt.view(), 320, 96);
#pragma once

#include "parallax/config.hpp"
#include "parallax/vision/image.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace parallax::vision {

inline Image<float> resize_bilinear(ImageView<const float> src, std::size_t width, std::size_t height)
{
    PARALLAX_ASSERT(!src.empty() && width > 0 && height > 0, "parallax::vision::resize_bilinear: empty image");
    Image<float> out(width, height, src.channels);
    const double sx = double(src.width) / double(width), sy = double(src.height) / double(height);
    for (std::size_t y = 0; y < height; ++y) {
        // Pixel centres map to (i + 0.5) * scale - 0.5, clamped at 0 (PyTorch's area_pixel_compute_source_index).
        const double fy = std::max(0.0, (double(y) + 0.5) * sy - 0.5);
        const auto y0 = std::min(std::size_t(fy), src.height - 1);
        const std::size_t y1 = std::min(y0 + 1, src.height - 1);
        const double wy = fy - double(y0);
        for (std::size_t x = 0; x < width; ++x) {
            const double fx = std::max(0.0, (double(x) + 0.5) * sx - 0.5);
            const auto x0 = std::min(std::size_t(fx), src.width - 1);
            const std::size_t x1 = std::min(x0 + 1, src.width - 1);
            const double wx = fx - double(x0);
            for (std::size_t c = 0; c < src.channels; ++c) {
                const double top = (1 - wx) * src(y0, x0, c) + wx * src(y0, x1, c);
                const double bot = (1 - wx) * src(y1, x0, c) + wx * src(y1, x1, c);
                out(y, x, c) = float((1 - wy) * top + wy * bot);
            }
        }
    }
    return out;
}

// Order-0 resize as scikit-image: output pixel i samples input floor((i + 0.5) * scale).
template <class T>
Image<std::remove_const_t<T>> resize_nearest(ImageView<T> src, std::size_t width, std::size_t height)
{
    PARALLAX_ASSERT(!src.empty() && width > 0 && height > 0, "parallax::vision::resize_nearest: empty image");
    Image<std::remove_const_t<T>> out(width, height, src.channels);
    const double sx = double(src.width) / double(width), sy = double(src.height) / double(height);
    for (std::size_t y = 0; y < height; ++y) {
        const auto yy = std::min(std::size_t((double(y) + 0.5) * sy), src.height - 1);
        for (std::size_t x = 0; x < width; ++x) {
            const auto xx = std::min(std::size_t((double(x) + 0.5) * sx), src.width - 1);
            for (std::size_t c = 0; c < src.channels; ++c) out(y, x, c) = src(yy, xx, c);
        }
    }
    return out;
}

}  // namespace parallax::vision
