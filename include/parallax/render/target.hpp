// parallax/render/target.hpp: where a frame goes: RGB8 and metric depth, plus the rasterizer's
// reusable scratch buffers.
//
// rgb is (H, W, 3) row-major, depth (H, W) in metres along the optical axis (+inf where only sky
// is seen). Keep one target per eye and environment and reuse it: after the first frame of a given
// size nothing is allocated.
//   parallax::render::RenderTarget left(64, 64);
//   parallax::render::render(scene, rig_left_camera, left);   // then left.rgb, left.depth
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
// Per-sample visibility (inverse depth, triangle) and per-object vertex scratch.
struct RasterBuffers {
    static constexpr std::size_t padding = 16;
    int width = 0, height = 0;                 // raster resolution (2x the target's when supersampling)
    std::vector<float> inv_depth;              // (h, w); 0 = nothing drawn (infinitely far)
    std::vector<std::uint32_t> triangle;       // (h, w); Scene::no_triangle where nothing is drawn
    std::vector<Eigen::Vector3f> camera_vertices;  // (V of the largest level), camera frame
    std::vector<ScreenVertex> screen_vertices;     // (same)
    std::vector<std::pair<float, std::uint32_t>> order;  // objects in view, nearest first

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
