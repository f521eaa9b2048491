// parallax/vision/color.hpp: the pixel conversions the evaluation pipeline needs, bit-exact with
// the thesis code's OpenCV and numpy calls.
//
// rgb_to_grey is cv::cvtColor(RGB2GRAY) on 8-bit data (fixed point 0.299/0.587/0.114, rounded);
// to_u8 is `(x * 255).astype(np.uint8)` (truncation, after clamping to [0, 1] where numpy would wrap).
//   auto grey = parallax::vision::rgb_to_grey(rgb.view());
//   auto u8 = parallax::vision::to_u8(prediction.view());
#pragma once

#include "parallax/config.hpp"
#include "parallax/vision/image.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace parallax::vision {

inline Image<std::uint8_t> rgb_to_grey(ImageView<const std::uint8_t> rgb)
{
    PARALLAX_ASSERT(rgb.channels == 3, "parallax::vision::rgb_to_grey: the image must be RGB");
    Image<std::uint8_t> g(rgb.width, rgb.height, 1);
    for (std::size_t y = 0; y < rgb.height; ++y)
        for (std::size_t x = 0; x < rgb.width; ++x) {
            // OpenCV's 14-bit coefficients (R 4899, G 9617, B 1868) with rounding.
            const std::uint32_t v = 4899u * rgb(y, x, 0) + 9617u * rgb(y, x, 1) + 1868u * rgb(y, x, 2) + (1u << 13);
            g(y, x) = std::uint8_t(v >> 14);
        }
    return g;
}

inline Image<std::uint8_t> to_u8(ImageView<const float> img)
{
    Image<std::uint8_t> out(img.width, img.height, img.channels);
    for (std::size_t y = 0; y < img.height; ++y)
        for (std::size_t i = 0; i < img.width * img.channels; ++i)
            out.data()[y * img.width * img.channels + i] = std::uint8_t(std::clamp(img.row(y)[i], 0.f, 1.f) * 255.f);
    return out;
}

}  // namespace parallax::vision
