// Mesh: transform (points, normals, winding under a mirror), translate, append.
#include "parallax/render/mesh.hpp"

#include "parallax/render/primitives.hpp"

#include <doctest/doctest.h>

using namespace parallax::render;

namespace {
bool outward(const Mesh& m, const Eigen::Vector3f& inside)
{
    for (const auto& t : m.triangles) {
        const Eigen::Vector3f a = m.positions[t[0]], b = m.positions[t[1]], c = m.positions[t[2]];
        if ((b - a).cross(c - a).dot((a + b + c) / 3.f - inside) <= 0.f) return false;
    }
    return true;
}
}  // namespace

TEST_CASE("Mesh: transform moves points and normals, and a mirror keeps the winding outward")
{
    Mesh box = make_box({1.f, 1.f, 1.f});
    Eigen::Affine3f t = Eigen::Affine3f::Identity();
    t.translate(Eigen::Vector3f(3.f, 0.f, 0.f));
    t.scale(Eigen::Vector3f(-1.f, 2.f, 1.f));  // mirror x, stretch y
    box.transform(t);
    CHECK(outward(box, {3.f, 0.f, 0.5f}));
    for (std::size_t i = 0; i < box.positions.size(); ++i) CHECK(box.normals[i].norm() == doctest::Approx(1.f));
    Mesh a = make_box({1.f, 1.f, 1.f});
    const auto n = a.vertex_count();
    a.append(make_box({1.f, 1.f, 1.f}).translate({5.f, 0.f, 0.f}));
    CHECK(a.vertex_count() == 2 * n);
    CHECK(a.triangles.back()[0] >= n);
    CHECK(a.positions.back().x() > 4.f);
    // A hand-made triangle: normals are normalised on the way in.
    Mesh tri;
    const auto i0 = tri.add_vertex({0.f, 0.f, 0.f}, {0.f, 0.f, 3.f});
    const auto i1 = tri.add_vertex({1.f, 0.f, 0.f}, {0.f, 0.f, 3.f});
    const auto i2 = tri.add_vertex({0.f, 1.f, 0.f}, {0.f, 0.f, 3.f});
    tri.add_triangle(i0, i1, i2);
    CHECK(tri.normals[1].z() == doctest::Approx(1.f));
    CHECK(outward(tri, {0.2f, 0.2f, -1.f}));
}
