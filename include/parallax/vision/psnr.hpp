// parallax/vision/psnr.hpp: peak signal-to-noise ratio with torchmetrics 0.11.4 semantics (SPEC §3.1).
//
// 10 log10(range^2 / MSE) over all H*W*C values of one image. Without an explicit range it is
// max(target, 0) - min(target, 0), as PeakSignalNoiseRatio() whose min/max states start at 0: for
// [0,1] images that is max(target). The thesis resets the metric per image and averages over images.
//   double db = parallax::vision::psnr(pred.view(), target.view());
//   double db2 = parallax::vision::psnr(pred.view(), target.view(), 1.0);   // fixed range
#pragma once

#include "parallax/config.hpp"
#include "parallax/vision/image.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace parallax::vision {

inline double psnr(ImageView<const float> pred, ImageView<const float> target, std::optional<double> data_range = std::nullopt)
{
    PARALLAX_ASSERT(pred.width == target.width && pred.height == target.height && pred.channels == target.channels,
                    "parallax::vision::psnr: prediction and target must have the same size and channels");
    PARALLAX_ASSERT(!target.empty(), "parallax::vision::psnr: empty image");
    double se = 0, lo = 0, hi = 0;
    for (std::size_t y = 0; y < target.height; ++y) {
        const float* p = pred.row(y);
        const float* t = target.row(y);
        for (std::size_t i = 0; i < target.width * target.channels; ++i) {
            const double d = double(p[i]) - double(t[i]);
            se += d * d;
            lo = std::min(lo, double(t[i]));
            hi = std::max(hi, double(t[i]));
        }
    }
    const double range = data_range ? *data_range : hi - lo;
    const double mse = se / double(target.pixels() * target.channels);
    if (mse == 0) return std::numeric_limits<double>::infinity();
    return 10.0 * std::log10(range * range / mse);
}

}  // namespace parallax::vision
