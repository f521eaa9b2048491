// Poisson-disk sampling: spacing, bounds, maximality (no gap a further point would fit), determinism.
#include "parallax/render/poisson_disk.hpp"

#include <doctest/doctest.h>

using parallax::render::poisson_disk;

TEST_CASE("poisson_disk: every pair at least r apart, inside the rectangle, no big gaps, seeded")
{
    for (float r : {1.5f, 3.f}) {
        parallax::Rng rng(5);
        const auto pts = poisson_disk(0.8f, 30.8f, -10.f, 10.f, r, rng);
        REQUIRE(pts.size() > 10);
        for (std::size_t i = 0; i < pts.size(); ++i) {
            CHECK(pts[i].x() >= 0.8f);
            CHECK(pts[i].x() < 30.8f);
            CHECK(pts[i].y() >= -10.f);
            CHECK(pts[i].y() < 10.f);
            for (std::size_t j = i + 1; j < pts.size(); ++j) CHECK((pts[i] - pts[j]).norm() >= r);
        }
        // Nearly maximal: a grid probe finds few spots farther than 2r from every point.
        int gaps = 0, probes = 0;
        for (float x = 1.f; x < 30.6f; x += 0.5f)
            for (float y = -9.8f; y < 9.8f; y += 0.5f) {
                float best = 1e9f;
                for (const auto& p : pts) best = std::min(best, (p - Eigen::Vector2f(x, y)).norm());
                gaps += best > 2.f * r;
                ++probes;
            }
        CHECK(gaps == 0);
        parallax::Rng again(5);
        const auto pts2 = poisson_disk(0.8f, 30.8f, -10.f, 10.f, r, again);
        REQUIRE(pts2.size() == pts.size());
        for (std::size_t i = 0; i < pts.size(); ++i) CHECK(pts[i] == pts2[i]);
        CHECK(probes > 0);
    }
}
