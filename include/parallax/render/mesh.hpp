// parallax/render/mesh.hpp: an indexed triangle mesh with per-vertex normals.
//
// Triangles are counter-clockwise seen from outside (their front), so the rasterizer can cull back
// faces. A vertex that sits on a crease is duplicated, one copy per face, each with that face's
// normal: flat faces stay flat and curved surfaces (cylinder sides, spheres) shade smoothly.
// Primitives are built in a local frame (render/primitives.hpp) and placed with `transform`.
//   parallax::render::Mesh m = parallax::render::make_cylinder(0.5f, 6.f, 16);
//   m.transform(Eigen::Affine3f(Eigen::Translation3f(4.f, 1.f, 0.f)));
#pragma once

#include "parallax/config.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <vector>

namespace parallax::render {

struct Mesh {
    std::vector<Eigen::Vector3f> positions;                 // (V)
    std::vector<Eigen::Vector3f> normals;                   // (V), unit length
    std::vector<std::array<std::uint32_t, 3>> triangles;    // (T), counter-clockwise from the front

    std::size_t vertex_count() const noexcept { return positions.size(); }
    std::size_t triangle_count() const noexcept { return triangles.size(); }

    std::uint32_t add_vertex(const Eigen::Vector3f& p, const Eigen::Vector3f& n)
    {
        positions.push_back(p);
        normals.push_back(n.normalized());
        return static_cast<std::uint32_t>(positions.size() - 1);
    }
    void add_triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) { triangles.push_back({a, b, c}); }

    // Moves the mesh; normals follow the inverse transpose so a non-uniform scale keeps them normal.
    Mesh& transform(const Eigen::Affine3f& t)
    {
        const Eigen::Matrix3f normal_matrix = t.linear().inverse().transpose();
        for (auto& p : positions) p = t * p;
        for (auto& n : normals) n = (normal_matrix * n).normalized();
        if (t.linear().determinant() < 0)  // a mirror flips the winding; restore counter-clockwise
            for (auto& tri : triangles) std::swap(tri[1], tri[2]);
        return *this;
    }
    Mesh& translate(const Eigen::Vector3f& d)
    {
        for (auto& p : positions) p += d;
        return *this;
    }
    // Appends `other` (same frame), so several parts can share one scene object.
    Mesh& append(const Mesh& other)
    {
        const auto base = static_cast<std::uint32_t>(positions.size());
        positions.insert(positions.end(), other.positions.begin(), other.positions.end());
        normals.insert(normals.end(), other.normals.begin(), other.normals.end());
        for (const auto& t : other.triangles) triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
        return *this;
    }
};

}  // namespace parallax::render
