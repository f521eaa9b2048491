// parallax/render/scenes.hpp: the thesis's two worlds, generated from a seed (SPEC Decision 13).
//
// make_indoor: a closed warehouse (x -6..40 m, y -12..12 m, ceiling 9 m; checker floor, textured
// walls) with red cylinders 0.5-1.0 m across and 5.2-7.6 m tall. make_outdoor: open textured
// ground with trees (trunk + crown) and bushes, no walls; the simulator keeps |y| <= 10 m. Obstacle
// centres are Poisson-disk samples of radius r (training U(1.5, 3) / U(3, 5), evaluation 3 / 5).
// World frame: x forward (spawn x = -1.8, goal x = 32), y left, z up. Each world returns its
// analytic obstacles for collision checks: cylinders and boxes by base centre (z = bottom), radius
// (boxes: half side) and height; spheres by centre and radius (height = 2 radius).
//   parallax::Rng rng(seed);
//   auto world = parallax::render::make_indoor(parallax::render::IndoorParams::training(rng), rng);
#pragma once

#include "parallax/core/random.hpp"
#include "parallax/render/poisson_disk.hpp"
#include "parallax/render/primitives.hpp"
#include "parallax/render/scene.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

namespace parallax::render {

struct Obstacle {
    enum class Kind { cylinder, sphere, box } kind;
    Eigen::Vector3f centre;  // base centre (z = bottom) for cylinders and boxes, centre for spheres
    float radius;            // boxes: half the side of their square footprint
    float height;            // spheres: 2 radius
};

struct Bounds {
    float x_min, x_max, y_min, y_max, z_floor, z_ceiling;  // z_ceiling = +inf outdoors
    bool walls;                                            // true: the x/y limits are solid walls
};

struct World {
    Scene scene;
    std::vector<Obstacle> obstacles;
    Bounds bounds;
};

struct IndoorParams {
    float poisson_radius = 3.f;                                           // evaluation value
    float area_x_min = 0.8f, area_x_max = 30.8f, area_y_min = -10.f, area_y_max = 10.f;  // where obstacles stand
    float diameter_min = 0.5f, diameter_max = 1.0f;
    float height_min = 5.2f, height_max = 7.6f;
    Bounds room{-6.f, 40.f, -12.f, 12.f, 0.f, 9.f, true};
    int segments = 32;  // facets of the finest level of detail (coarser ones are used far away)

    static IndoorParams training(Rng& rng)
    {
        IndoorParams p;
        p.poisson_radius = rng.uniform(1.5f, 3.f);
        return p;
    }
    static IndoorParams evaluation() { return {}; }
};

struct OutdoorParams {
    float poisson_radius = 5.f;  // evaluation value
    float area_x_min = -8.f, area_x_max = 50.f, area_y_min = -25.f, area_y_max = 25.f;
    // No obstacle stands where the drone spawns (x -1.8, |y| <= 8) or just in front of it.
    float clear_x_min = -4.f, clear_x_max = 0.8f, clear_y = 10.f;
    float bush_fraction = 0.25f;
    float trunk_radius_min = 0.12f, trunk_radius_max = 0.25f, trunk_height_min = 1.8f, trunk_height_max = 3.2f;
    float crown_radius_min = 1.0f, crown_radius_max = 1.8f;
    float bush_radius_min = 0.4f, bush_radius_max = 0.9f;
    float ground_size = 400.f;
    Bounds bounds{-6.f, 40.f, -10.f, 10.f, 0.f, std::numeric_limits<float>::infinity(), false};

    static OutdoorParams training(Rng& rng)
    {
        OutdoorParams p;
        p.poisson_radius = rng.uniform(3.f, 5.f);
        return p;
    }
    static OutdoorParams evaluation() { return {}; }
};

namespace detail {
// Levels of detail chosen by the on-screen radius of the cylinder itself (the bounding sphere of a
// tall cylinder is far wider), so silhouettes stay within about a quarter pixel.
inline void add_cylinder(Scene& scene, const Eigen::Vector3f& base, float radius, float height, int segments,
                         const Material& mat, bool top_cap)
{
    const float bound = 0.5f * std::sqrt(4.f * radius * radius + height * height);
    const float s = bound / radius;  // bounding-sphere pixels per cylinder-radius pixel
    auto level = [&](int seg, float min_px) {
        return LevelOfDetail{make_cylinder(radius, height, seg, top_cap, false).translate(base), min_px * s};
    };
    if (segments > 16)
        scene.add({level(segments, 12.f), level(16, 3.f), level(8, 1.2f), level(6, 0.f)}, mat);
    else
        scene.add({level(segments, 3.f), level(std::max(3, segments / 2), 1.2f), level(std::max(3, segments / 3), 0.f)}, mat);
}
inline void add_sphere(Scene& scene, const Eigen::Vector3f& centre, float radius, const Material& mat)
{
    auto level = [&](int rings, int seg, float min_px) {
        return LevelOfDetail{make_sphere(radius, rings, seg).translate(centre), min_px};
    };
    scene.add({level(12, 24, 12.f), level(8, 16, 4.f), level(6, 10, 1.5f), level(4, 6, 0.f)}, mat);
}
// A plane of size (a, b) whose +z side is turned by `r`, centred at `c`.
inline Mesh placed_plane(float a, float b, const Eigen::Matrix3f& r, const Eigen::Vector3f& c)
{
    Eigen::Affine3f t = Eigen::Affine3f::Identity();
    t.translate(c);
    t.rotate(r);
    return make_plane(a, b).transform(t);
}
inline Eigen::Vector3f jitter(const Eigen::Vector3f& c, float amount, Rng& rng)
{
    return (c * (1.f + rng.uniform(-amount, amount))).cwiseMax(0.f).cwiseMin(1.f);
}
}  // namespace detail

inline World make_indoor(const IndoorParams& p, Rng& rng)
{
    World w;
    w.bounds = p.room;
    const Bounds& b = p.room;
    const float pi = std::numbers::pi_v<float>;
    const float lx = b.x_max - b.x_min, ly = b.y_max - b.y_min, lz = b.z_ceiling - b.z_floor;
    const float mx = 0.5f * (b.x_min + b.x_max), my = 0.5f * (b.y_min + b.y_max), mz = 0.5f * (b.z_floor + b.z_ceiling);
    Scene& s = w.scene;
    s.lighting.sun_direction = Eigen::Vector3f(-0.55f, 0.45f, 0.7f).normalized();  // the roof lights, roughly; slanted so cylinder sides shade
    s.lighting.sun_colour = {0.62f, 0.62f, 0.6f};
    s.lighting.ambient = {0.42f, 0.42f, 0.44f};
    const auto rx = [](float a) { return Eigen::AngleAxisf(a, Eigen::Vector3f::UnitX()).toRotationMatrix(); };
    const auto ry = [](float a) { return Eigen::AngleAxisf(a, Eigen::Vector3f::UnitY()).toRotationMatrix(); };
    // Floor (concrete tiles), ceiling, and four walls facing inwards.
    s.add(detail::placed_plane(lx, ly, Eigen::Matrix3f::Identity(), {mx, my, b.z_floor}),
          Material::checker({0.62f, 0.60f, 0.56f}, {0.45f, 0.44f, 0.42f}, 2.f));
    s.add(detail::placed_plane(lx, ly, rx(pi), {mx, my, b.z_ceiling}), Material::noise({0.55f, 0.55f, 0.58f}, {0.38f, 0.38f, 0.42f}, 3.f, 2, 11));
    const Material wall = Material::noise({0.70f, 0.72f, 0.76f}, {0.42f, 0.45f, 0.52f}, 1.5f, 2, 23);
    s.add(detail::placed_plane(lx, lz, rx(0.5f * pi), {mx, b.y_max, mz}), wall);
    s.add(detail::placed_plane(lx, lz, rx(-0.5f * pi), {mx, b.y_min, mz}), wall);
    s.add(detail::placed_plane(lz, ly, ry(-0.5f * pi), {b.x_max, my, mz}), wall);
    s.add(detail::placed_plane(lz, ly, ry(0.5f * pi), {b.x_min, my, mz}), wall);
    // Red cylinders at Poisson-disk centres.
    const auto centres = poisson_disk(p.area_x_min, p.area_x_max, p.area_y_min, p.area_y_max, p.poisson_radius, rng);
    for (const auto& c : centres) {
        const float radius = 0.5f * rng.uniform(p.diameter_min, p.diameter_max);
        const float height = rng.uniform(p.height_min, p.height_max);
        Material red = Material::noise(detail::jitter({0.78f, 0.12f, 0.10f}, 0.08f, rng), {0.58f, 0.07f, 0.06f}, 0.4f, 2,
                                       std::uint32_t(rng.next_u32()));
        const Eigen::Vector3f base(c.x(), c.y(), b.z_floor);
        detail::add_cylinder(s, base, radius, height, p.segments, red, height < lz);
        w.obstacles.push_back({Obstacle::Kind::cylinder, base, radius, height});
    }
    return w;
}

inline World make_outdoor(const OutdoorParams& p, Rng& rng)
{
    World w;
    w.bounds = p.bounds;
    Scene& s = w.scene;
    const float pi = std::numbers::pi_v<float>;
    const float sun_azimuth = rng.uniform(0.f, 2.f * pi), sun_elevation = rng.uniform(0.5f, 1.2f);
    s.lighting.sun_direction = Eigen::Vector3f(std::cos(sun_azimuth) * std::cos(sun_elevation),
                                               std::sin(sun_azimuth) * std::cos(sun_elevation), std::sin(sun_elevation));
    const float cx = 0.5f * (p.area_x_min + p.area_x_max), cy = 0.5f * (p.area_y_min + p.area_y_max);
    s.add(detail::placed_plane(p.ground_size, p.ground_size, Eigen::Matrix3f::Identity(), {cx, cy, p.bounds.z_floor}),
          Material::noise({0.40f, 0.52f, 0.24f}, {0.24f, 0.33f, 0.14f}, 2.5f, 3, std::uint32_t(rng.next_u32())));
    const auto centres = poisson_disk(p.area_x_min, p.area_x_max, p.area_y_min, p.area_y_max, p.poisson_radius, rng);
    const float z0 = p.bounds.z_floor;
    for (const auto& c : centres) {
        if (c.x() >= p.clear_x_min && c.x() <= p.clear_x_max && std::abs(c.y()) <= p.clear_y) continue;
        const std::uint32_t seed = rng.next_u32();
        if (rng.uniform() < p.bush_fraction) {
            const float r = rng.uniform(p.bush_radius_min, p.bush_radius_max);
            const Eigen::Vector3f centre(c.x(), c.y(), z0 + 0.6f * r);
            detail::add_sphere(s, centre, r, Material::noise(detail::jitter({0.22f, 0.42f, 0.14f}, 0.15f, rng), {0.10f, 0.24f, 0.07f}, 0.35f, 2, seed));
            w.obstacles.push_back({Obstacle::Kind::sphere, centre, r, 2.f * r});
            continue;
        }
        const float tr = rng.uniform(p.trunk_radius_min, p.trunk_radius_max);
        const float th = rng.uniform(p.trunk_height_min, p.trunk_height_max);
        const float cr = rng.uniform(p.crown_radius_min, p.crown_radius_max);
        const Eigen::Vector3f base(c.x(), c.y(), z0);
        const Eigen::Vector3f crown(c.x(), c.y(), z0 + th + 0.75f * cr);
        // The trunk reaches into the crown so no gap shows between them.
        detail::add_cylinder(s, base, tr, th + 0.5f * cr, 12,
                             Material::noise({0.45f, 0.33f, 0.22f}, {0.28f, 0.19f, 0.12f}, 0.25f, 2, seed), false);
        detail::add_sphere(s, crown, cr, Material::noise(detail::jitter({0.26f, 0.50f, 0.17f}, 0.15f, rng), {0.11f, 0.29f, 0.08f}, 0.45f, 2, seed + 1));
        w.obstacles.push_back({Obstacle::Kind::cylinder, base, tr, th + 0.5f * cr});
        w.obstacles.push_back({Obstacle::Kind::sphere, crown, cr, 2.f * cr});
    }
    return w;
}

}  // namespace parallax::render
