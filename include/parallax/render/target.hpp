// parallax/render/target.hpp: where a frame goes: RGB8 and metric depth, plus the rasterizer's
// reusable scratch buffers.
//
// rgb is (H, W, 3) row-major, depth (H, W) in metres along the optical axis (+inf where only sky
// is seen). Keep one target per eye and environment and reuse it: after the first frame of a given
// size nothing is allocated.
//   parallax::render::RenderTarget left(64, 64);
//   parallax::render::draw(scene, rig_left_camera, left);   // then left.rgb, left.depth
#pragma once

#include "parallax/config.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace parallax::render {

namespace detail {
struct ScreenVertex {
    float x, y;  // pixels, centres at integers
    float iz;    // 1 / depth: linear in screen space, so it interpolates exactly
};
// Up to span_samples samples of one raster row, shaded as a batch. Every sample's colour is
// base + w delta (linear RGB, lighting folded in), w being the noise value (0 for solid, checker
// and sky), so the noise of all the span's noise samples runs as one SIMD kernel.
inline constexpr std::size_t span_samples = 64;
struct ShadedSpan {
    static constexpr std::size_t cap = span_samples + 16;  // padded to whole batches of up to 16 lanes
    alignas(64) float z[cap];                             // depth along the optical axis, +inf = sky
    alignas(64) float r[cap], g[cap], b[cap];             // shaded linear colour
    alignas(64) float px[cap], py[cap], pz[cap];          // world point (garbage for sky)
    // The noise samples, compacted: where they go, the kernel's inputs and output, and delta.
    alignas(64) float ns[cap], nt[cap], noct[cap], nscale[cap], nfp2[cap], nw[cap];
    alignas(64) float ndr[cap], ndg[cap], ndb[cap];
    alignas(64) std::uint32_t nseed[cap], ndst[cap];
    alignas(64) std::int32_t qr[cap], qg[cap], qb[cap];  // colour as bytes (to_bytes)
    // The SIMD path's surface constants per sample, written once per run of one triangle: colour
    // and colour2 under the sample's light, texture axes (0: x y, 1: x z, 2: y z), 1 / scale, noise
    // cell, octaves (0: no noise), checker (1) or not (0), noise seed.
    alignas(64) float l1r[cap], l1g[cap], l1b[cap], l2r[cap], l2g[cap], l2b[cap];
    alignas(64) float axis[cap], inv_scale[cap], cell[cap], octaves[cap], checker[cap];
    alignas(64) std::uint32_t seed[cap];
    // Smooth samples instead get their normal and light in the SIMD pass: smooth (1) or not (0),
    // two-sided (1) or not, and where their triangle's smooth record and material colours start.
    alignas(64) float smooth[cap], two_sided[cap];
    alignas(64) std::int32_t record[cap], colours[cap];
};

// Per-sample visibility (inverse depth, triangle) and per-object vertex scratch.
struct RasterBuffers {
    static constexpr std::size_t padding = 16;
    int width = 0, height = 0;                 // raster resolution (2x the target's when supersampling)
    std::vector<float> inv_depth;              // (h, w); 0 = nothing drawn (infinitely far)
    std::vector<std::uint32_t> triangle;       // (h, w); Scene::no_triangle where nothing is drawn
    std::vector<Eigen::Vector3f> camera_vertices;  // (V of the largest level), camera frame
    std::vector<ScreenVertex> screen_vertices;     // (same)
    std::vector<std::pair<float, std::uint32_t>> order;  // objects in view, nearest first
    std::vector<ShadedSpan> spans;                       // shading scratch (two rows when supersampling)

    void resize(int w, int h)
    {
        if (w == width && h == height) return;
        width = w;
        height = h;
        // One SIMD batch (up to 16 lanes) of padding: the rasterizer reads and writes whole batches.
        inv_depth.assign(std::size_t(w) * std::size_t(h) + padding, 0.f);
        triangle.assign(std::size_t(w) * std::size_t(h) + padding, std::numeric_limits<std::uint32_t>::max());
    }
};
}  // namespace detail

struct RenderTarget {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgb;  // (H, W, 3)
    std::vector<float> depth;       // (H, W), metres; +inf = sky
    detail::RasterBuffers raster;   // scratch, owned by the rasterizer

    RenderTarget() = default;
    RenderTarget(int w, int h) { resize(w, h); }

    void resize(int w, int h)
    {
        PARALLAX_ASSERT(w > 0 && h > 0, "parallax::render::RenderTarget: width and height must be positive");
        if (w == width && h == height) return;
        width = w;
        height = h;
        rgb.assign(std::size_t(w) * std::size_t(h) * 3, 0);
        depth.assign(std::size_t(w) * std::size_t(h), std::numeric_limits<float>::infinity());
    }

    const std::uint8_t* pixel(int x, int y) const { return rgb.data() + (std::size_t(y) * std::size_t(width) + std::size_t(x)) * 3; }
    float depth_at(int x, int y) const { return depth[std::size_t(y) * std::size_t(width) + std::size_t(x)]; }
};

}  // namespace parallax::render
