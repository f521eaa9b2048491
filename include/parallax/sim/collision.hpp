// parallax/sim/collision.hpp: does the drone's body sphere touch the world? (SPEC Decision 13)
//
// The body is a sphere (default radius 0.25 m). It touches a vertical cylinder, a sphere or an
// axis-aligned square box when the closest point of the solid lies within the radius; it touches
// a wall, the floor or the ceiling when its surface crosses the plane. Bounds without walls (the
// outdoor |y| <= 10 m corridor) are left when the centre crosses them, which also ends an episode.
//   auto c = parallax::sim::contact(world, position, 0.25);
//   if (c != parallax::sim::Contact::none) { /* crashed */ }
#pragma once

#include "parallax/render/scenes.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <string_view>
#include <vector>

namespace parallax::sim {

enum class Contact { none, obstacle, wall, floor, ceiling, out_of_bounds };

inline std::string_view to_string(Contact c) noexcept
{
    switch (c) {
        case Contact::none: return "none";
        case Contact::obstacle: return "obstacle";
        case Contact::wall: return "wall";
        case Contact::floor: return "floor";
        case Contact::ceiling: return "ceiling";
        case Contact::out_of_bounds: return "out_of_bounds";
    }
    return "?";
}

// Squared distance from p to the closest point of the obstacle's solid (0 inside).
inline double distance_squared(const render::Obstacle& o, const Eigen::Vector3d& p) noexcept
{
    const Eigen::Vector3d c = o.centre.cast<double>();
    const double r = o.radius, h = o.height;
    switch (o.kind) {
        case render::Obstacle::Kind::sphere: {
            const double d = std::max(0.0, (p - c).norm() - r);
            return d * d;
        }
        case render::Obstacle::Kind::cylinder: {
            const double radial = std::max(0.0, std::hypot(p.x() - c.x(), p.y() - c.y()) - r);
            const double dz = p.z() - std::clamp(p.z(), c.z(), c.z() + h);
            return radial * radial + dz * dz;
        }
        case render::Obstacle::Kind::box: {
            const double dx = p.x() - std::clamp(p.x(), c.x() - r, c.x() + r);
            const double dy = p.y() - std::clamp(p.y(), c.y() - r, c.y() + r);
            const double dz = p.z() - std::clamp(p.z(), c.z(), c.z() + h);
            return dx * dx + dy * dy + dz * dz;
        }
    }
    return 0.0;
}

// Obstacles first (the usual crash), then floor, ceiling and the side limits.
inline Contact contact(const std::vector<render::Obstacle>& obstacles, const render::Bounds& b, const Eigen::Vector3d& p,
                       double radius) noexcept
{
    const double r2 = radius * radius;
    for (const render::Obstacle& o : obstacles)
        if (distance_squared(o, p) < r2) return Contact::obstacle;
    if (p.z() - radius < b.z_floor) return Contact::floor;
    if (p.z() + radius > b.z_ceiling) return Contact::ceiling;
    const double m = b.walls ? radius : 0.0;
    if (p.x() - m < b.x_min || p.x() + m > b.x_max || p.y() - m < b.y_min || p.y() + m > b.y_max)
        return b.walls ? Contact::wall : Contact::out_of_bounds;
    return Contact::none;
}
inline Contact contact(const render::World& world, const Eigen::Vector3d& p, double radius) noexcept
{
    return contact(world.obstacles, world.bounds, p, radius);
}

}  // namespace parallax::sim
