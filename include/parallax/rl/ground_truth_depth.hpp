// parallax/rl/ground_truth_depth.hpp: the privileged ceiling extractor: the simulator's true depth as image features (SPEC Decision 22).
//
// Not in the thesis. The policy sees the left camera's metric depth, min-pooled over Pool x Pool
// blocks (the nearest surface in each block is what a collision depends on) and scaled as the depth
// tasks' targets, min(depth / depth_max, 1) with sky = 1; nothing is learned. With Pool = 1 at the
// CPU preset its (H / Pool) * (W / Pool) features equal the other extractors' count (the CNN
// bottleneck's H/16 * W/16 * 256 and depth output's H * W). If PPO cannot learn with it, the
// environment, the reward, the observation scaling or PPO is at fault, not the auxiliary task.
//   parallax::rl::GroundTruthDepth<Shape<32, 32, 3>> fx;   // 1024 features
//   fx.features_from_depth(depth_metres, batch, out);        // out: (batch, feature_size)
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/shape.hpp"

#include <algorithm>
#include <cstddef>

namespace parallax::rl {

template <ShapeType ImageShape, std::size_t Pool = 1>
class GroundTruthDepth {
    static_assert(ImageShape::rank == 3 && ImageShape::dim(2) == 3, "parallax::rl::GroundTruthDepth: images are Shape<H, W, 3>");
    static_assert(Pool > 0 && ImageShape::dim(0) % Pool == 0 && ImageShape::dim(1) % Pool == 0,
                  "parallax::rl::GroundTruthDepth: the pooling block must divide the image");

public:
    using image_shape = ImageShape;
    using value_type = float;
    static constexpr bool trained_by_rl = false;
    static constexpr bool uses_depth = true;  // NavPpo passes the frames' depth instead of their images
    static constexpr std::size_t pool = Pool;
    static constexpr std::size_t height = ImageShape::dim(0), width = ImageShape::dim(1);
    static constexpr std::size_t feature_size = (height / Pool) * (width / Pool);

    float depth_max = 30.f;  // m, as AuxTrainerConfig::depth_max

    void init(Rng&) {}

    // depth: (batch, H, W) metres (+inf = sky); out: (batch, feature_size), row-major blocks.
    void features_from_depth(const float* depth, std::size_t batch, float* out) const
    {
        for (std::size_t b = 0; b < batch; ++b) {
            const float* d = depth + b * height * width;
            float* o = out + b * feature_size;
            for (std::size_t by = 0; by < height / Pool; ++by)
                for (std::size_t bx = 0; bx < width / Pool; ++bx) {
                    float m = depth_max;  // NaN-free: anything farther, and +inf, reads as depth_max
                    for (std::size_t y = by * Pool; y < (by + 1) * Pool; ++y)
                        for (std::size_t x = bx * Pool; x < (bx + 1) * Pool; ++x) m = std::min(m, d[y * width + x]);
                    o[by * (width / Pool) + bx] = std::max(m, 0.f) / depth_max;
                }
        }
    }

    template <class F>
    void visit_parameters(F&&) {}
    template <class F>
    void visit_buffers(F&&) {}
};

}  // namespace parallax::rl
