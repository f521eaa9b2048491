// parallax/vision/synthetic_stereo.hpp: textured stereo pairs with exact ground-truth disparity, for
// testing and benchmarking stereo matchers where no rendered or real data is at hand.
//
// A slanted background plane plus fronto-parallel rectangles at random disparities, each with its own
// multi-octave value-noise texture attached to the surface, rendered into both rectified views with
// 4x horizontal supersampling and sensor noise. Output: 8-bit grey left/right (H, W) and the left
// view's disparity (H, W) with invalid_disparity where the point is occluded in the right view.
//   parallax::Rng rng(7);
//   auto pair = parallax::vision::make_synthetic_stereo(320, 240, 48.f, rng);
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/random.hpp"
#include "parallax/vision/image.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace parallax::vision {

struct SyntheticStereo {
    Image<std::uint8_t> left, right;  // (H, W) grey
    Image<float> disparity;           // (H, W) left view; invalid_disparity (-1) where occluded
};

struct SyntheticStereoOptions {
    std::size_t boxes = 8;
    float noise_sigma = 1.5f;    // grey levels, independent per view
    float right_gain = 1.02f;    // a small radiometric difference between the cameras
    float texture_scale = 5.f;   // pixels per coarsest noise cell
};

namespace detail {
struct NoiseTexture {
    std::size_t cells;
    float scale;
    std::vector<float> grid;  // (octaves, cells, cells)
    float base, contrast;

    NoiseTexture(Rng& rng, float s) : cells(64), scale(s), grid(3 * 64 * 64), base(rng.uniform(60.f, 190.f)), contrast(rng.uniform(30.f, 60.f))
    {
        for (auto& v : grid) v = rng.uniform(-1.f, 1.f);
    }
    float octave(std::size_t o, float u, float v) const
    {
        const float fu = u - std::floor(u), fv = v - std::floor(v);
        const auto iu = std::size_t(std::int64_t(std::floor(u)) & 63), iv = std::size_t(std::int64_t(std::floor(v)) & 63);
        const float* g = grid.data() + o * cells * cells;
        auto at = [&](std::size_t a, std::size_t b) { return g[(b & 63) * cells + (a & 63)]; };
        const float top = at(iu, iv) * (1 - fu) + at(iu + 1, iv) * fu;
        const float bot = at(iu, iv + 1) * (1 - fu) + at(iu + 1, iv + 1) * fu;
        return top * (1 - fv) + bot * fv;
    }
    float operator()(float u, float v) const
    {
        const float a = u / scale, b = v / scale;
        return base + contrast * (0.55f * octave(0, a, b) + 0.3f * octave(1, 2.1f * a, 2.1f * b) + 0.15f * octave(2, 4.3f * a, 4.3f * b));
    }
};

struct Layer {
    // Footprint in left-image coordinates; disparity d(u, y) = d0 + du * u + dv * y.
    float x0, y0, x1, y1;
    float d0, du, dv;
    NoiseTexture tex;
    bool covers_left(float u, float y) const { return u >= x0 && u < x1 && y >= y0 && y < y1; }
    float disparity(float u, float y) const { return d0 + du * u + dv * y; }
    // The left coordinate u whose point lands at right coordinate xr (u - d(u) = xr).
    float left_of_right(float xr, float y) const { return (xr + d0 + dv * y) / (1 - du); }
};
}  // namespace detail

inline SyntheticStereo make_synthetic_stereo(std::size_t width, std::size_t height, float max_disparity, Rng& rng,
                                             const SyntheticStereoOptions& opt = {})
{
    PARALLAX_ASSERT(width >= 8 && height >= 8 && max_disparity > 2, "parallax::vision::make_synthetic_stereo: image or disparity range too small");
    const float w = float(width), h = float(height);
    std::vector<detail::Layer> layers;
    // Background: a slanted plane (a ground-like gradient from 10% to 35% of the range).
    const float dlo = 0.1f * max_disparity, dhi = 0.35f * max_disparity;
    layers.push_back({-1e9f, -1e9f, 1e9f, 1e9f, dlo, 0.05f * (dhi - dlo) / w, 0.95f * (dhi - dlo) / h, detail::NoiseTexture(rng, opt.texture_scale)});
    for (std::size_t i = 0; i < opt.boxes; ++i) {
        const float bw = rng.uniform(0.08f, 0.3f) * w, bh = rng.uniform(0.1f, 0.4f) * h;
        const float x0 = rng.uniform(-0.1f * w, w - 0.5f * bw), y0 = rng.uniform(-0.1f * h, h - 0.5f * bh);
        const float d = rng.uniform(0.4f, 0.97f) * max_disparity;
        layers.push_back({x0, y0, x0 + bw, y0 + bh, d, 0.f, 0.f, detail::NoiseTexture(rng, opt.texture_scale * rng.uniform(0.6f, 1.4f))});
    }
    // The front-most layer is the one of largest disparity (nearest).
    auto visible_left = [&](float u, float y) {
        std::size_t best = 0;
        float bd = -1e30f;
        for (std::size_t l = 0; l < layers.size(); ++l)
            if (layers[l].covers_left(u, y) && layers[l].disparity(u, y) > bd) bd = layers[l].disparity(u, y), best = l;
        return best;
    };
    auto visible_right = [&](float xr, float y, float& u_out) {
        std::size_t best = 0;
        float bd = -1e30f;
        for (std::size_t l = 0; l < layers.size(); ++l) {
            const float u = layers[l].left_of_right(xr, y);
            if (layers[l].covers_left(u, y) && layers[l].disparity(u, y) > bd) bd = layers[l].disparity(u, y), best = l, u_out = u;
        }
        return best;
    };

    SyntheticStereo out{Image<std::uint8_t>(width, height, 1), Image<std::uint8_t>(width, height, 1), Image<float>(width, height, 1)};
    Rng noise = rng.split(1);
    constexpr int ss = 4;
    for (std::size_t y = 0; y < height; ++y) {
        const float yc = float(y) + 0.5f;
        for (std::size_t x = 0; x < width; ++x) {
            float acc_l = 0, acc_r = 0;
            for (int s = 0; s < ss; ++s) {
                const float xs = float(x) + (float(s) + 0.5f) / ss;
                acc_l += layers[visible_left(xs, yc)].tex(xs, yc);
                float u = xs;
                const std::size_t lr = visible_right(xs, yc, u);
                acc_r += layers[lr].tex(u, yc);
            }
            const float xc = float(x) + 0.5f;
            const std::size_t l = visible_left(xc, yc);
            const float d = layers[l].disparity(xc, yc);
            float u = 0;
            const bool seen = xc - d >= 0 && visible_right(xc - d, yc, u) == l;
            out.disparity(y, x) = seen ? d : -1.f;
            auto q = [](float v) { return std::uint8_t(std::clamp(std::lround(v), 0l, 255l)); };
            out.left(y, x) = q(acc_l / ss + opt.noise_sigma * noise.normal());
            out.right(y, x) = q(opt.right_gain * acc_r / ss + opt.noise_sigma * noise.normal());
        }
    }
    return out;
}

}  // namespace parallax::vision
