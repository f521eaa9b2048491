// parallax/vision/depth_metrics.hpp: the monocular-depth errors of Eigen et al. (2014) as Table II reports them.
//
// Input: ground truth and prediction in metres, both (H, W) single channel, same size. A pixel counts
// when min_depth < gt < max_depth and it lies inside the crop (Eigen crop by default, SPEC §3.2 step 4);
// the prediction is clamped to [min_depth, max_depth] (80 m cap, Garg et al.). No median scaling unless
// asked (Decision 9). Images are averaged plainly with DepthErrorMean (no 87/88 factor).
//   auto e = parallax::vision::depth_errors(gt.view(), pred.view());            // e.abs_rel, e.a1, ...
//   mean.add(e); report(mean.mean());
#pragma once

#include "parallax/config.hpp"
#include "parallax/vision/image.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace parallax::vision {

enum class DepthCrop { none, eigen, garg };

struct DepthEvalOptions {
    float min_depth = 1e-3f;
    float max_depth = 80.f;
    DepthCrop crop = DepthCrop::eigen;
    bool median_scaling = false;  // Monodepth2's monocular protocol; the thesis does not scale
};

// Half-open pixel window [x0, x1) x [y0, y1).
struct Window {
    std::size_t x0, y0, x1, y1;
};

// The crops as Monodepth2 and the thesis code compute them: fractions of the ground-truth size,
// truncated towards zero (for 375x1242 Eigen gives rows 124..341, cols 44..1196).
inline Window depth_crop_window(DepthCrop crop, std::size_t width, std::size_t height)
{
    const double h = double(height), w = double(width);
    auto at = [](double v) { return static_cast<std::size_t>(v); };
    switch (crop) {
    case DepthCrop::eigen: return {at(0.0359477 * w), at(0.3324324 * h), at(0.96405229 * w), at(0.91351351 * h)};
    case DepthCrop::garg: return {at(0.03594771 * w), at(0.40810811 * h), at(0.96405229 * w), at(0.99189189 * h)};
    case DepthCrop::none: break;
    }
    return {0, 0, width, height};
}

struct DepthErrors {
    double abs_rel = 0, sq_rel = 0, rmse = 0, rmse_log = 0, a1 = 0, a2 = 0, a3 = 0;
    std::size_t pixels = 0;  // valid ground-truth pixels that entered the means
    double scale = 1;        // the median ratio applied (1 without median scaling)
};

// Errors over the valid pixels of one image. An image without a valid pixel gives pixels == 0 and
// all-zero errors; DepthErrorMean skips it.
inline DepthErrors depth_errors(ImageView<const float> gt, ImageView<const float> pred, const DepthEvalOptions& opt = {})
{
    PARALLAX_ASSERT(gt.width == pred.width && gt.height == pred.height,
                    "parallax::vision::depth_errors: ground truth and prediction must have the same size (resize the prediction first)");
    PARALLAX_ASSERT(gt.channels == 1 && pred.channels == 1, "parallax::vision::depth_errors: depth maps have one channel");
    PARALLAX_ASSERT(opt.min_depth > 0 && opt.max_depth > opt.min_depth, "parallax::vision::depth_errors: need 0 < min_depth < max_depth");
    const Window win = depth_crop_window(opt.crop, gt.width, gt.height);
    std::vector<float> g, p;
    for (std::size_t y = win.y0; y < win.y1; ++y)
        for (std::size_t x = win.x0; x < win.x1; ++x) {
            const float gv = gt(y, x);
            if (!(gv > opt.min_depth && gv < opt.max_depth)) continue;  // also drops NaN
            g.push_back(gv);
            p.push_back(pred(y, x));
        }
    DepthErrors e;
    e.pixels = g.size();
    if (g.empty()) return e;
    if (opt.median_scaling) {
        auto median = [](std::vector<float> v) {
            const std::size_t m = v.size() / 2;
            std::nth_element(v.begin(), v.begin() + m, v.end());
            if (v.size() % 2) return double(v[m]);
            return 0.5 * (double(v[m]) + double(*std::max_element(v.begin(), v.begin() + m)));  // numpy's median
        };
        e.scale = median(g) / median(p);
    }
    double n1 = 0, n2 = 0, n3 = 0, abs_rel = 0, sq_rel = 0, se = 0, se_log = 0;
    for (std::size_t i = 0; i < g.size(); ++i) {
        const double gv = g[i];
        double pv = double(p[i]) * e.scale;
        if (!(pv >= opt.min_depth)) pv = opt.min_depth;  // NaN (no match) counts as the nearest depth
        pv = std::min(pv, double(opt.max_depth));
        const double t = std::max(gv / pv, pv / gv);
        n1 += t < 1.25;
        n2 += t < 1.25 * 1.25;
        n3 += t < 1.25 * 1.25 * 1.25;
        const double d = gv - pv;
        abs_rel += std::abs(d) / gv;
        sq_rel += d * d / gv;
        se += d * d;
        const double dl = std::log(gv) - std::log(pv);
        se_log += dl * dl;
    }
    const double n = double(g.size());
    e.abs_rel = abs_rel / n;
    e.sq_rel = sq_rel / n;
    e.rmse = std::sqrt(se / n);
    e.rmse_log = std::sqrt(se_log / n);
    e.a1 = n1 / n;
    e.a2 = n2 / n;
    e.a3 = n3 / n;
    return e;
}

// Plain mean over images (each image weighs the same, whatever its number of valid pixels).
class DepthErrorMean {
public:
    void add(const DepthErrors& e)
    {
        if (e.pixels == 0) return;
        sum_.abs_rel += e.abs_rel;
        sum_.sq_rel += e.sq_rel;
        sum_.rmse += e.rmse;
        sum_.rmse_log += e.rmse_log;
        sum_.a1 += e.a1;
        sum_.a2 += e.a2;
        sum_.a3 += e.a3;
        sum_.pixels += e.pixels;
        ++images_;
    }
    std::size_t images() const noexcept { return images_; }
    DepthErrors mean() const
    {
        DepthErrors m = sum_;
        if (images_ == 0) return m;
        const double n = double(images_);
        m.abs_rel /= n;
        m.sq_rel /= n;
        m.rmse /= n;
        m.rmse_log /= n;
        m.a1 /= n;
        m.a2 /= n;
        m.a3 /= n;
        return m;
    }

private:
    DepthErrors sum_;
    std::size_t images_ = 0;
};

}  // namespace parallax::vision
