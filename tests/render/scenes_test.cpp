// The thesis's worlds (SPEC Decision 13): obstacle counts, sizes and spacing, clear spawn zone,
// bounds, and seeded determinism down to the rendered bytes.
#include "parallax/render/scenes.hpp"

#include "parallax/render/rasterizer.hpp"
#include "parallax/render/stereo.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax::render;

namespace {
float min_spacing(const std::vector<Obstacle>& obs, Obstacle::Kind kind)
{
    float best = 1e9f;
    for (std::size_t i = 0; i < obs.size(); ++i)
        for (std::size_t j = i + 1; j < obs.size(); ++j)
            if (obs[i].kind == kind && obs[j].kind == kind) {
                const Eigen::Vector2f d(obs[i].centre.x() - obs[j].centre.x(), obs[i].centre.y() - obs[j].centre.y());
                best = std::min(best, d.norm());
            }
    return best;
}
std::vector<std::uint8_t> frame(const World& w)
{
    const auto rig = StereoRig::asymmetric(Intrinsics::from_hfov(64, 64, 91.f));
    RenderTarget t;
    draw(w.scene, rig.left(Eigen::Quaternionf::Identity(), {-1.8f, 0.f, 3.f}), t);
    return t.rgb;
}
}  // namespace

TEST_CASE("make_indoor: red cylinders, Poisson spacing, warehouse bounds")
{
    for (std::uint64_t seed = 0; seed < 3; ++seed) {
        parallax::Rng rng(seed);
        const IndoorParams p = IndoorParams::training(rng);
        CHECK(p.poisson_radius >= 1.5f);
        CHECK(p.poisson_radius <= 3.f);
        const World w = make_indoor(p, rng);
        REQUIRE(w.obstacles.size() > 20);
        // A maximal Poisson set covers the area: at least area / (pi r^2) points.
        CHECK(double(w.obstacles.size()) > 30.0 * 20.0 / (3.1416 * p.poisson_radius * p.poisson_radius));
        CHECK(min_spacing(w.obstacles, Obstacle::Kind::cylinder) >= p.poisson_radius);
        for (const auto& o : w.obstacles) {
            CHECK(o.kind == Obstacle::Kind::cylinder);
            CHECK(o.radius >= 0.25f);
            CHECK(o.radius <= 0.5f);
            CHECK(o.height >= 5.2f);
            CHECK(o.height <= 7.6f);
            CHECK(o.centre.z() == 0.f);
            CHECK(o.centre.x() >= 0.8f);
            CHECK(o.centre.x() <= 30.8f);
            CHECK(std::abs(o.centre.y()) <= 10.f);
        }
        CHECK(w.bounds.walls);
        CHECK(w.bounds.x_min == -6.f);
        CHECK(w.bounds.x_max == 40.f);
        CHECK(w.bounds.y_max == 12.f);
        CHECK(w.bounds.z_ceiling == 9.f);
        CHECK(w.scene.objects().size() == 6 + w.obstacles.size());  // floor, ceiling, 4 walls
    }
}

TEST_CASE("make_outdoor: trees and bushes, clear spawn zone, open bounds")
{
    parallax::Rng rng(4);
    const OutdoorParams p = OutdoorParams::training(rng);
    CHECK(p.poisson_radius >= 3.f);
    CHECK(p.poisson_radius <= 5.f);
    const World w = make_outdoor(p, rng);
    int trunks = 0, spheres = 0;
    for (const auto& o : w.obstacles) {
        trunks += o.kind == Obstacle::Kind::cylinder;
        spheres += o.kind == Obstacle::Kind::sphere;
        CHECK(!(o.centre.x() >= p.clear_x_min && o.centre.x() <= p.clear_x_max && std::abs(o.centre.y()) <= p.clear_y));
        if (o.kind == Obstacle::Kind::sphere) CHECK(o.height == doctest::Approx(2.f * o.radius));
    }
    CHECK(trunks > 10);
    CHECK(spheres > trunks);  // every tree has a crown, and there are bushes
    CHECK(min_spacing(w.obstacles, Obstacle::Kind::cylinder) >= p.poisson_radius);
    CHECK(!w.bounds.walls);
    CHECK(std::isinf(w.bounds.z_ceiling));
    CHECK(w.bounds.y_min == -10.f);
    CHECK(w.bounds.y_max == 10.f);
}

TEST_CASE("scenes: the same seed gives the same world and byte-identical images")
{
    for (int outdoor = 0; outdoor < 2; ++outdoor) {
        auto make = [&](std::uint64_t seed) {
            parallax::Rng rng(seed);
            return outdoor ? make_outdoor(OutdoorParams::training(rng), rng) : make_indoor(IndoorParams::training(rng), rng);
        };
        const World a = make(9), b = make(9), c = make(10);
        REQUIRE(a.obstacles.size() == b.obstacles.size());
        for (std::size_t i = 0; i < a.obstacles.size(); ++i) CHECK(a.obstacles[i].centre == b.obstacles[i].centre);
        const auto fa = frame(a), fb = frame(b), fc = frame(c);
        CHECK(fa == fb);
        CHECK(fa != fc);
    }
}
