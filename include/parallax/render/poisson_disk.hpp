// parallax/render/poisson_disk.hpp: seeded Poisson-disk points in a rectangle (Bridson 2007).
//
// Every pair of points is at least `radius` apart and no more points fit, up to Bridson's k = 30
// candidates per active point; the result depends only on the Rng's state. This is how obstacles
// are scattered (SPEC §4.1: radius U(1.5, 3) m indoors in training, 3 m in evaluation).
//   parallax::Rng rng(7);
//   auto centres = parallax::render::poisson_disk(0.8f, 30.8f, -10.f, 10.f, 3.f, rng);
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/random.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <utility>
#include <vector>

namespace parallax::render {

inline std::vector<Eigen::Vector2f> poisson_disk(float x_min, float x_max, float y_min, float y_max, float radius, Rng& rng,
                                                 int candidates = 30)
{
    PARALLAX_ASSERT(x_max > x_min && y_max > y_min, "parallax::render::poisson_disk: the rectangle must have positive area");
    PARALLAX_ASSERT(radius > 0.f, "parallax::render::poisson_disk: the radius must be positive");
    const float cell = radius / std::sqrt(2.f);  // at most one point per grid cell
    const int gw = int(std::ceil((x_max - x_min) / cell)), gh = int(std::ceil((y_max - y_min) / cell));
    PARALLAX_ASSERT(double(gw) * double(gh) < 1e8, "parallax::render::poisson_disk: the radius is too small for this rectangle");
    std::vector<std::int32_t> grid(std::size_t(gw) * std::size_t(gh), -1);
    std::vector<Eigen::Vector2f> points;
    std::vector<std::uint32_t> active;
    auto cell_of = [&](const Eigen::Vector2f& p) {
        return std::pair<int, int>{std::min(gw - 1, int((p.x() - x_min) / cell)), std::min(gh - 1, int((p.y() - y_min) / cell))};
    };
    auto insert = [&](const Eigen::Vector2f& p) {
        const auto [cx, cy] = cell_of(p);
        grid[std::size_t(cy) * std::size_t(gw) + std::size_t(cx)] = std::int32_t(points.size());
        active.push_back(std::uint32_t(points.size()));
        points.push_back(p);
    };
    auto fits = [&](const Eigen::Vector2f& p) {
        if (p.x() < x_min || p.x() >= x_max || p.y() < y_min || p.y() >= y_max) return false;
        const auto [cx, cy] = cell_of(p);
        for (int j = std::max(0, cy - 2); j <= std::min(gh - 1, cy + 2); ++j)
            for (int i = std::max(0, cx - 2); i <= std::min(gw - 1, cx + 2); ++i) {
                const std::int32_t q = grid[std::size_t(j) * std::size_t(gw) + std::size_t(i)];
                if (q >= 0 && (points[std::size_t(q)] - p).squaredNorm() < radius * radius) return false;
            }
        return true;
    };
    insert({rng.uniform(x_min, x_max), rng.uniform(y_min, y_max)});
    while (!active.empty()) {
        const std::size_t a = rng.below(active.size());
        const Eigen::Vector2f base = points[active[a]];
        bool placed = false;
        for (int k = 0; k < candidates && !placed; ++k) {
            // Uniform by area in the annulus [r, 2r).
            const float rr = radius * std::sqrt(1.f + 3.f * rng.uniform());
            const float t = 2.f * std::numbers::pi_v<float> * rng.uniform();
            const Eigen::Vector2f p = base + rr * Eigen::Vector2f(std::cos(t), std::sin(t));
            if (fits(p)) {
                insert(p);
                placed = true;
            }
        }
        if (!placed) {
            active[a] = active.back();
            active.pop_back();
        }
    }
    return points;
}

}  // namespace parallax::render
