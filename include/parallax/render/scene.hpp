// parallax/render/scene.hpp: what the rasterizer draws: objects (meshes in world coordinates, each
// with a material and optional coarser levels of detail) under a sun and a sky.
//
// A scene is built once per episode and then only read, so any number of cameras (two eyes, N
// environments on N threads) can render it at the same time. Meshes are copied in world
// coordinates; each object keeps a bounding sphere so whole objects outside the view are skipped.
//   parallax::render::Scene scene;
//   scene.add(parallax::render::make_cylinder(0.4f, 6.f).translate({5.f, 0.f, 0.f}), Material::solid({0.8f, 0.1f, 0.1f}));
#pragma once

#include "parallax/config.hpp"
#include "parallax/render/material.hpp"
#include "parallax/render/mesh.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <vector>

namespace parallax::render {

struct Lighting {
    Eigen::Vector3f sun_direction = Eigen::Vector3f(0.35f, 0.25f, 0.9f).normalized();  // towards the sun
    Eigen::Vector3f sun_colour{0.7f, 0.7f, 0.66f};
    Eigen::Vector3f ambient{0.38f, 0.38f, 0.42f};
    Eigen::Vector3f sky_horizon{0.80f, 0.86f, 0.94f};  // sky colour looking level ...
    Eigen::Vector3f sky_zenith{0.36f, 0.55f, 0.86f};   // ... and straight up
};

// One level of detail: the mesh and the smallest on-screen radius (pixels) it is used from.
struct LevelOfDetail {
    Mesh mesh;
    float min_pixels = 0.f;
};

class Scene {
public:
    static constexpr std::uint32_t no_triangle = std::numeric_limits<std::uint32_t>::max();

    struct Triangle {
        std::array<std::uint32_t, 3> v;  // indices into positions() / normals()
        std::uint32_t material;
        bool smooth;                     // vertex normals differ: interpolate them
        Eigen::Vector3f normal;          // unit face normal (front side)
        // Barycentric gradients: for p on the triangle, weight 1 = g1.(p - v0), weight 2 = g2.(p - v0).
        Eigen::Vector3f g1, g2;
    };
    struct Range {
        std::uint32_t vertex_begin, vertex_count, triangle_begin, triangle_count;
        float min_pixels;
    };
    struct Object {
        Eigen::Vector3f centre;  // bounding sphere of all levels
        float radius;
        std::uint32_t lod_begin, lod_count;  // into lods(), finest first
        std::uint32_t material;
        Eigen::Vector3f box_lo, box_hi;      // axis-aligned bounds of all levels (occlusion tests)
    };

    Lighting lighting;

    // Adds a mesh already placed in world coordinates; returns the object's index.
    std::uint32_t add(const Mesh& mesh, const Material& material) { return add({LevelOfDetail{mesh, 0.f}}, material); }

    // Adds levels of detail, finest first; the level drawn is the first whose min_pixels is at most
    // the object's projected radius. The coarsest level should have min_pixels = 0.
    std::uint32_t add(std::initializer_list<LevelOfDetail> levels, const Material& material)
    {
        return add(levels.begin(), levels.end(), material);
    }
    template <class It>
    std::uint32_t add(It first, It last, const Material& material)
    {
        PARALLAX_ASSERT(first != last, "parallax::render::Scene::add: an object needs at least one mesh");
        const auto mat = add_material(material);
        Object obj{};
        obj.lod_begin = std::uint32_t(lods_.size());
        obj.material = mat;
        Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
        for (It it = first; it != last; ++it) {
            const Mesh& m = it->mesh;
            PARALLAX_ASSERT(m.positions.size() == m.normals.size(), "parallax::render::Scene::add: a mesh needs one normal per vertex");
            PARALLAX_ASSERT(!m.triangles.empty(), "parallax::render::Scene::add: a mesh needs at least one triangle");
            Range r{std::uint32_t(positions_.size()), std::uint32_t(m.positions.size()), std::uint32_t(triangles_.size()),
                    std::uint32_t(m.triangles.size()), it->min_pixels};
            for (const auto& p : m.positions) {
                lo = lo.cwiseMin(p);
                hi = hi.cwiseMax(p);
            }
            positions_.insert(positions_.end(), m.positions.begin(), m.positions.end());
            normals_.insert(normals_.end(), m.normals.begin(), m.normals.end());
            for (const auto& t : m.triangles) {
                PARALLAX_ASSERT(t[0] < r.vertex_count && t[1] < r.vertex_count && t[2] < r.vertex_count,
                                "parallax::render::Scene::add: a triangle indexes a vertex the mesh does not have");
                Triangle tri;
                tri.v = {t[0] + r.vertex_begin, t[1] + r.vertex_begin, t[2] + r.vertex_begin};
                tri.material = mat;
                const Eigen::Vector3f &a = positions_[tri.v[0]], &b = positions_[tri.v[1]], &c = positions_[tri.v[2]];
                const Eigen::Vector3f n = (b - a).cross(c - a);
                tri.normal = n.norm() > 0 ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f(m.normals[t[0]]);
                const float nn = n.squaredNorm();
                tri.g1 = nn > 0 ? Eigen::Vector3f((c - a).cross(n) / nn) : Eigen::Vector3f::Zero();
                tri.g2 = nn > 0 ? Eigen::Vector3f(n.cross(b - a) / nn) : Eigen::Vector3f::Zero();
                tri.smooth = false;
                for (int k = 0; k < 3; ++k) tri.smooth |= (normals_[tri.v[k]] - tri.normal).squaredNorm() > 1e-8f;
                triangles_.push_back(tri);
                const Eigen::Vector3f* rec[6] = {&a, &tri.g1, &tri.g2, &normals_[tri.v[0]], &normals_[tri.v[1]], &normals_[tri.v[2]]};
                for (const auto* v : rec) smooth_records_.insert(smooth_records_.end(), {v->x(), v->y(), v->z()});
            }
            lods_.push_back(r);
        }
        obj.lod_count = std::uint32_t(lods_.size()) - obj.lod_begin;
        obj.centre = 0.5f * (lo + hi);
        obj.radius = 0.5f * (hi - lo).norm();
        obj.box_lo = lo;
        obj.box_hi = hi;
        objects_.push_back(obj);
        return std::uint32_t(objects_.size() - 1);
    }

    void clear()
    {
        positions_.clear();
        normals_.clear();
        triangles_.clear();
        lods_.clear();
        objects_.clear();
        materials_.clear();
        smooth_records_.clear();
        material_colours_.clear();
    }

    const std::vector<Eigen::Vector3f>& positions() const noexcept { return positions_; }
    const std::vector<Eigen::Vector3f>& normals() const noexcept { return normals_; }
    const std::vector<Triangle>& triangles() const noexcept { return triangles_; }
    const std::vector<Range>& lods() const noexcept { return lods_; }
    const std::vector<Object>& objects() const noexcept { return objects_; }
    const std::vector<Material>& materials() const noexcept { return materials_; }
    // Per triangle, smooth_record_size floats: v0 position, g1, g2, and the three vertex normals; per
    // material, colour then colour2. Flat copies the SIMD shader gathers by lane.
    static constexpr std::size_t smooth_record_size = 18;
    const std::vector<float>& smooth_records() const noexcept { return smooth_records_; }
    const std::vector<float>& material_colours() const noexcept { return material_colours_; }
    // The most vertices any one level holds: the rasterizer's per-object scratch size.
    std::uint32_t max_level_vertices() const noexcept
    {
        std::uint32_t m = 0;
        for (const auto& r : lods_) m = std::max(m, r.vertex_count);
        return m;
    }

private:
    std::uint32_t add_material(const Material& m)
    {
        materials_.push_back(m);
        material_colours_.insert(material_colours_.end(), {m.colour.x(), m.colour.y(), m.colour.z(), m.colour2.x(), m.colour2.y(), m.colour2.z()});
        return std::uint32_t(materials_.size() - 1);
    }

    std::vector<Eigen::Vector3f> positions_;  // (V) world frame
    std::vector<Eigen::Vector3f> normals_;    // (V)
    std::vector<Triangle> triangles_;         // (T)
    std::vector<Range> lods_;
    std::vector<Object> objects_;
    std::vector<Material> materials_;
    std::vector<float> smooth_records_;    // (T, smooth_record_size)
    std::vector<float> material_colours_;  // (materials, 6)
};

}  // namespace parallax::render
