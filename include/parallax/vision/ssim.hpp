// parallax/vision/ssim.hpp: structural similarity (Wang et al. 2004) with torchmetrics 0.11.4 semantics.
//
// Per channel: 11x11 Gaussian window (sigma 1.5, size int(3.5 sigma + 0.5) * 2 + 1), K1 = 0.01,
// K2 = 0.03, range = max(pred range, target range) unless given. torchmetrics reflect-pads by 5 and
// crops 5 px of the SSIM map, which leaves exactly the windows inside the image, so this computes
// the 'valid' map directly and returns its mean over C, H-10, W-10 (SPEC §3.1). Needs H, W >= 11.
//   double s = parallax::vision::ssim(pred.view(), target.view());
//   parallax::vision::SsimOptions o; o.data_range = 1.0; s = ssim(pred.view(), target.view(), o);
#pragma once

#include "parallax/config.hpp"
#include "parallax/vision/image.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

namespace parallax::vision {

struct SsimOptions {
    double sigma = 1.5;
    double k1 = 0.01, k2 = 0.03;
    std::optional<double> data_range;  // none: max(pred.max - pred.min, target.max - target.min)
};

// The normalised 1-D Gaussian torchmetrics builds (taps at -(n-1)/2 ... (n-1)/2).
inline std::vector<double> gaussian_taps(double sigma)
{
    const int n = int(3.5 * sigma + 0.5) * 2 + 1;
    std::vector<double> g(static_cast<std::size_t>(n));
    double sum = 0;
    for (int i = 0; i < n; ++i) {
        const double x = (i - (n - 1) / 2.0) / sigma;
        sum += g[std::size_t(i)] = std::exp(-0.5 * x * x);
    }
    for (auto& v : g) v /= sum;
    return g;
}

inline double ssim(ImageView<const float> pred, ImageView<const float> target, const SsimOptions& opt = {})
{
    PARALLAX_ASSERT(pred.width == target.width && pred.height == target.height && pred.channels == target.channels,
                    "parallax::vision::ssim: prediction and target must have the same size and channels");
    const std::vector<double> g = gaussian_taps(opt.sigma);
    const std::size_t k = g.size();
    PARALLAX_ASSERT(target.width >= k && target.height >= k, "parallax::vision::ssim: the image must be at least as large as the Gaussian window (11x11)");
    double range = 0;
    if (opt.data_range) {
        range = *opt.data_range;
    } else {
        auto span = [](ImageView<const float> v) {
            double lo = double(v.row(0)[0]), hi = lo;
            for (std::size_t y = 0; y < v.height; ++y)
                for (std::size_t i = 0; i < v.width * v.channels; ++i) lo = std::min(lo, double(v.row(y)[i])), hi = std::max(hi, double(v.row(y)[i]));
            return hi - lo;
        };
        range = std::max(span(pred), span(target));
    }
    const double c1 = (opt.k1 * range) * (opt.k1 * range), c2 = (opt.k2 * range) * (opt.k2 * range);
    const std::size_t w = target.width, h = target.height, ow = w - k + 1, oh = h - k + 1, nc = target.channels;

    // Separable filtering of the five moment maps: rows first (valid), then columns (valid).
    std::vector<double> rows(5 * h * ow);  // (5, H, OW)
    double total = 0;
    for (std::size_t c = 0; c < nc; ++c) {
        for (std::size_t y = 0; y < h; ++y)
            for (std::size_t x = 0; x < ow; ++x) {
                double m[5] = {0, 0, 0, 0, 0};
                for (std::size_t i = 0; i < k; ++i) {
                    const double p = double(pred(y, x + i, c)), t = double(target(y, x + i, c));
                    m[0] += g[i] * p, m[1] += g[i] * t, m[2] += g[i] * p * p, m[3] += g[i] * t * t, m[4] += g[i] * p * t;
                }
                for (std::size_t j = 0; j < 5; ++j) rows[(j * h + y) * ow + x] = m[j];
            }
        for (std::size_t y = 0; y < oh; ++y)
            for (std::size_t x = 0; x < ow; ++x) {
                double m[5] = {0, 0, 0, 0, 0};
                for (std::size_t i = 0; i < k; ++i)
                    for (std::size_t j = 0; j < 5; ++j) m[j] += g[i] * rows[(j * h + y + i) * ow + x];
                const double mp2 = m[0] * m[0], mt2 = m[1] * m[1], mpt = m[0] * m[1];
                const double sp = m[2] - mp2, st = m[3] - mt2, spt = m[4] - mpt;
                total += ((2 * mpt + c1) * (2 * spt + c2)) / ((mp2 + mt2 + c1) * (sp + st + c2));
            }
    }
    return total / double(nc * oh * ow);
}

}  // namespace parallax::vision
