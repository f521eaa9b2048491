// parallax/render/primitives.hpp: plane, box, cylinder, cone and sphere meshes.
//
// Local frames: the plane lies in z = 0 facing +z, centred on the origin; box, cylinder and cone
// stand on z = 0 with their axis along +z (the base centre is the origin, as obstacles are
// described); the sphere is centred on the origin. Curved sides have smooth normals, flat faces
// flat ones. `segments` counts the facets around the axis.
//   auto trunk = parallax::render::make_cylinder(0.2f, 3.f, 12);
//   auto crown = parallax::render::make_sphere(1.5f, 8, 12).translate({0.f, 0.f, 4.f});
#pragma once

#include "parallax/render/mesh.hpp"

#include <cmath>
#include <numbers>

namespace parallax::render {

namespace detail {
// A quad seen from its front as a, b, c, d counter-clockwise, all with normal n.
inline void add_quad(Mesh& m, const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                     const Eigen::Vector3f& d, const Eigen::Vector3f& n)
{
    const auto ia = m.add_vertex(a, n), ib = m.add_vertex(b, n), ic = m.add_vertex(c, n), id = m.add_vertex(d, n);
    m.add_triangle(ia, ib, ic);
    m.add_triangle(ia, ic, id);
}
// A flat disc of `segments` facets at height z facing +z (up) or -z.
inline void add_disc(Mesh& m, float radius, float z, int segments, bool up)
{
    const Eigen::Vector3f n(0.f, 0.f, up ? 1.f : -1.f);
    const auto centre = m.add_vertex({0.f, 0.f, z}, n);
    const auto first = static_cast<std::uint32_t>(m.positions.size());
    for (int i = 0; i < segments; ++i) {
        const float a = 2.f * std::numbers::pi_v<float> * float(i) / float(segments);
        m.add_vertex({radius * std::cos(a), radius * std::sin(a), z}, n);
    }
    for (int i = 0; i < segments; ++i) {
        const auto p = first + std::uint32_t(i), q = first + std::uint32_t((i + 1) % segments);
        if (up) m.add_triangle(centre, p, q);
        else m.add_triangle(centre, q, p);
    }
}
}  // namespace detail

// size_x by size_y in z = 0, facing +z, cut into `divisions` x `divisions` quads.
inline Mesh make_plane(float size_x, float size_y, int divisions = 1)
{
    PARALLAX_ASSERT(size_x > 0 && size_y > 0 && divisions >= 1, "parallax::render::make_plane: sizes and divisions must be positive");
    Mesh m;
    const Eigen::Vector3f n(0.f, 0.f, 1.f);
    const auto row = std::uint32_t(divisions + 1);
    for (int j = 0; j <= divisions; ++j)
        for (int i = 0; i <= divisions; ++i)
            m.add_vertex({size_x * (float(i) / float(divisions) - 0.5f), size_y * (float(j) / float(divisions) - 0.5f), 0.f}, n);
    for (std::uint32_t j = 0; j < std::uint32_t(divisions); ++j)
        for (std::uint32_t i = 0; i < std::uint32_t(divisions); ++i) {
            const auto a = j * row + i;
            m.add_triangle(a, a + 1, a + row + 1);
            m.add_triangle(a, a + row + 1, a + row);
        }
    return m;
}

// An axis-aligned box of the given size, standing on z = 0, centred in x and y.
inline Mesh make_box(const Eigen::Vector3f& size)
{
    PARALLAX_ASSERT(size.minCoeff() > 0, "parallax::render::make_box: every side must be positive");
    Mesh m;
    const Eigen::Vector3f h(0.5f * size.x(), 0.5f * size.y(), 0.5f * size.z());
    const Eigen::Vector3f centre(0.f, 0.f, h.z());
    const Eigen::Vector3f ex = Eigen::Vector3f::UnitX(), ey = Eigen::Vector3f::UnitY(), ez = Eigen::Vector3f::UnitZ();
    // Each face: outward normal n and in-face axes u, v with u x v = n, so c-u-v, c+u-v, c+u+v, c-u+v
    // runs counter-clockwise seen from outside.
    const Eigen::Vector3f faces[6][3] = {{ex, ey, ez}, {-ex, -ey, ez}, {ey, -ex, ez}, {-ey, ex, ez}, {ez, ex, ey}, {-ez, ey, ex}};
    for (const auto& f : faces) {
        const Eigen::Vector3f n = f[0], u = f[1].cwiseProduct(h), v = f[2].cwiseProduct(h);
        const Eigen::Vector3f c = centre + n.cwiseProduct(h);
        detail::add_quad(m, c - u - v, c + u - v, c + u + v, c - u + v, n);
    }
    return m;
}

// A closed cylinder of `segments` facets, base centre at the origin, top at z = height.
inline Mesh make_cylinder(float radius, float height, int segments = 16, bool top_cap = true, bool bottom_cap = true)
{
    PARALLAX_ASSERT(radius > 0 && height > 0 && segments >= 3, "parallax::render::make_cylinder: needs radius, height > 0 and >= 3 segments");
    Mesh m;
    const auto first = static_cast<std::uint32_t>(m.positions.size());
    for (int i = 0; i < segments; ++i) {
        const float a = 2.f * std::numbers::pi_v<float> * float(i) / float(segments);
        const Eigen::Vector3f n(std::cos(a), std::sin(a), 0.f);
        m.add_vertex({radius * n.x(), radius * n.y(), 0.f}, n);
        m.add_vertex({radius * n.x(), radius * n.y(), height}, n);
    }
    for (int i = 0; i < segments; ++i) {
        const auto b0 = first + 2u * std::uint32_t(i), t0 = b0 + 1;
        const auto b1 = first + 2u * std::uint32_t((i + 1) % segments), t1 = b1 + 1;
        m.add_triangle(b0, b1, t1);
        m.add_triangle(b0, t1, t0);
    }
    if (top_cap) detail::add_disc(m, radius, height, segments, true);
    if (bottom_cap) detail::add_disc(m, radius, 0.f, segments, false);
    return m;
}

// A cone of `segments` facets, base centre at the origin, apex at z = height.
inline Mesh make_cone(float radius, float height, int segments = 16, bool base = true)
{
    PARALLAX_ASSERT(radius > 0 && height > 0 && segments >= 3, "parallax::render::make_cone: needs radius, height > 0 and >= 3 segments");
    Mesh m;
    const float pi = std::numbers::pi_v<float>;
    auto slant_normal = [&](float a) { return Eigen::Vector3f(height * std::cos(a), height * std::sin(a), radius); };
    for (int i = 0; i < segments; ++i) {
        const float a0 = 2.f * pi * float(i) / float(segments), a1 = 2.f * pi * float(i + 1) / float(segments);
        const auto b0 = m.add_vertex({radius * std::cos(a0), radius * std::sin(a0), 0.f}, slant_normal(a0));
        const auto b1 = m.add_vertex({radius * std::cos(a1), radius * std::sin(a1), 0.f}, slant_normal(a1));
        // One apex copy per facet with the mid-facet normal: a shared apex normal would be vertical.
        const auto apex = m.add_vertex({0.f, 0.f, height}, slant_normal(0.5f * (a0 + a1)));
        m.add_triangle(b0, b1, apex);
    }
    if (base) detail::add_disc(m, radius, 0.f, segments, false);
    return m;
}

// A UV sphere centred on the origin: `rings` bands from pole to pole, `segments` around.
inline Mesh make_sphere(float radius, int rings = 8, int segments = 16)
{
    PARALLAX_ASSERT(radius > 0 && rings >= 2 && segments >= 3, "parallax::render::make_sphere: needs radius > 0, >= 2 rings and >= 3 segments");
    Mesh m;
    const float pi = std::numbers::pi_v<float>;
    const auto cols = std::uint32_t(segments + 1);  // the seam column is duplicated
    for (int i = 0; i <= rings; ++i) {
        const float theta = pi * float(i) / float(rings);  // 0 at the north pole (+z)
        for (int j = 0; j <= segments; ++j) {
            const float phi = 2.f * pi * float(j % segments) / float(segments);
            const Eigen::Vector3f n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
            m.add_vertex(radius * n, n);
        }
    }
    for (std::uint32_t i = 0; i < std::uint32_t(rings); ++i)
        for (std::uint32_t j = 0; j < std::uint32_t(segments); ++j) {
            const auto a = i * cols + j, b = (i + 1) * cols + j;  // a: upper ring, b: lower ring
            if (i + 1 < std::uint32_t(rings)) m.add_triangle(a, b, b + 1);  // degenerate at the south pole
            if (i > 0) m.add_triangle(a, b + 1, a + 1);                     // degenerate at the north pole
        }
    return m;
}

}  // namespace parallax::render
