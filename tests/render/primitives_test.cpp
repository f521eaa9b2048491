// Primitive meshes: closed (every edge shared by two triangles with opposite direction), vertices on
// the analytic surface, outward counter-clockwise winding, and the documented local frames.
#include "parallax/render/primitives.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <map>
#include <utility>

using namespace parallax::render;

namespace {
// Closed and consistently wound: each directed edge appears once and its reverse once. Vertices are
// welded by position first, since creases duplicate them.
bool closed(const Mesh& m)
{
    std::map<std::tuple<long, long, long>, int> weld;
    std::vector<int> id(m.positions.size());
    for (std::size_t i = 0; i < m.positions.size(); ++i) {
        const auto& p = m.positions[i];
        const auto key = std::make_tuple(std::lround(p.x() * 1e4f), std::lround(p.y() * 1e4f), std::lround(p.z() * 1e4f));
        id[i] = weld.emplace(key, int(weld.size())).first->second;
    }
    std::map<std::pair<int, int>, int> edges;
    for (const auto& t : m.triangles)
        for (int k = 0; k < 3; ++k) ++edges[{id[t[k]], id[t[(k + 1) % 3]]}];
    for (const auto& [e, n] : edges)
        if (n != 1 || edges.count({e.second, e.first}) == 0 || edges.at({e.second, e.first}) != 1) return false;
    return true;
}
// Every face normal points away from `inside` (counter-clockwise seen from outside).
bool outward(const Mesh& m, const Eigen::Vector3f& inside)
{
    for (const auto& t : m.triangles) {
        const Eigen::Vector3f a = m.positions[t[0]], b = m.positions[t[1]], c = m.positions[t[2]];
        if ((b - a).cross(c - a).dot((a + b + c) / 3.f - inside) <= 0.f) return false;
    }
    return true;
}
}  // namespace

TEST_CASE("primitives: closed, outward, on their surfaces")
{
    const Mesh box = make_box({2.f, 1.f, 3.f});
    CHECK(box.triangle_count() == 12);
    CHECK(closed(box));
    CHECK(outward(box, {0.f, 0.f, 1.5f}));
    for (const auto& p : box.positions) {
        CHECK(std::abs(p.x()) == doctest::Approx(1.f));
        CHECK(std::abs(p.y()) == doctest::Approx(0.5f));
        CHECK((p.z() == 0.f || p.z() == 3.f));
    }
    const Mesh cyl = make_cylinder(0.5f, 6.f, 12);
    CHECK(cyl.triangle_count() == 12 * 4);
    CHECK(closed(cyl));
    CHECK(outward(cyl, {0.f, 0.f, 3.f}));
    for (std::size_t i = 0; i < cyl.positions.size(); ++i) {
        const auto& p = cyl.positions[i];
        const float r = std::hypot(p.x(), p.y());
        CHECK((r == doctest::Approx(0.5f) || r < 1e-6f));
        CHECK((p.z() == 0.f || p.z() == 6.f));
        if (std::abs(cyl.normals[i].z()) < 0.5f) CHECK((cyl.normals[i] - Eigen::Vector3f(p.x(), p.y(), 0.f) / 0.5f).norm() < 1e-5f);
    }
    const Mesh cone = make_cone(1.f, 2.f, 10);
    CHECK(closed(cone));
    CHECK(outward(cone, {0.f, 0.f, 0.5f}));
    const Mesh sph = make_sphere(2.f, 6, 9);
    CHECK(sph.triangle_count() == 2 * 9 * (6 - 1));
    CHECK(closed(sph));
    CHECK(outward(sph, Eigen::Vector3f::Zero()));
    for (std::size_t i = 0; i < sph.positions.size(); ++i) {
        CHECK(sph.positions[i].norm() == doctest::Approx(2.f));
        CHECK((sph.normals[i] - sph.positions[i] / 2.f).norm() < 1e-5f);
    }
    const Mesh plane = make_plane(4.f, 2.f, 3);
    CHECK(plane.triangle_count() == 18);
    CHECK(outward(plane, {0.f, 0.f, -1.f}));
    CHECK_THROWS_AS(make_cylinder(0.5f, 1.f, 2), parallax::Error);
}
