// parallax/render/rasterizer.hpp: draw(scene, camera, target): one frame, single-threaded.
//
// Pipeline (tinyrenderer's names, no global state): cull objects by bounding sphere against the
// view frustum, pick a level of detail, transform vertices to the camera frame, cull back faces,
// clip against the near plane, rasterize into a visibility buffer (1/depth z-buffer + triangle id),
// then shade every sample once: world point from the depth along the pixel ray (exact, so textures
// and normals interpolate perspective-correctly), Lambert + ambient under the sun, sky elsewhere.
// Shading runs in spans of 64 samples of a row (shade_span): a scalar walk stores each run of one
// triangle's constants, then normals of smooth samples, textures, noise and sky run in SIMD batches
// over the span (shade_sample and shade_span_reference are the references).
// Edge functions are evaluated per pixel from a canonical vertex order with a top-left rule, so
// triangles that share an edge never both draw, nor both miss, a pixel on it.
//   parallax::render::RenderTarget target(64, 64);
//   parallax::render::draw(scene, camera, target, {.supersample = true});
#pragma once

#include "parallax/render/camera.hpp"
#include "parallax/render/scene.hpp"
#include "parallax/render/target.hpp"

#include <Eigen/Core>
#include "parallax/core/detail/simd_include.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

namespace parallax::render {

struct RenderOptions {
    // 2x2 supersampling: colours are the mean of four samples, depth the nearest of them.
    bool supersample = false;
};

namespace detail {

// One edge a->b as E(p) = A (p.x - o.x) + B (p.y - o.y), o the lexicographically smaller end: the
// triangle on the other side computes exactly -E, bit for bit.
struct Edge {
    float a, b, ox, oy;
    bool owns_zero;  // top-left rule: a pixel exactly on the edge belongs to this side
};
inline Edge make_edge(const ScreenVertex& p, const ScreenVertex& q) noexcept
{
    const bool swap = (p.x > q.x) || (p.x == q.x && p.y > q.y);
    const ScreenVertex& o = swap ? q : p;
    const ScreenVertex& e = swap ? p : q;
    Edge ed{o.y - e.y, e.x - o.x, o.x, o.y, false};
    if (swap) ed.a = -ed.a, ed.b = -ed.b;
    ed.owns_zero = ed.a > 0.f || (ed.a == 0.f && ed.b > 0.f);
    return ed;
}

template <class Arch>
inline void raster_triangle(ScreenVertex p0, ScreenVertex p1, ScreenVertex p2, std::uint32_t id, RasterBuffers& buf) noexcept
{
    float area = (p1.x - p0.x) * (p2.y - p0.y) - (p1.y - p0.y) * (p2.x - p0.x);
    if (area < 0.f) {
        std::swap(p1, p2);
        area = -area;
    }
    if (!(area > 0.f)) return;  // degenerate or NaN
    const float fw = float(buf.width - 1), fh = float(buf.height - 1);
    const float x_lo = std::max(0.f, std::ceil(std::min({p0.x, p1.x, p2.x})));
    const float x_hi = std::min(fw, std::floor(std::max({p0.x, p1.x, p2.x})));
    const float y_lo = std::max(0.f, std::ceil(std::min({p0.y, p1.y, p2.y})));
    const float y_hi = std::min(fh, std::floor(std::max({p0.y, p1.y, p2.y})));
    if (!(x_lo <= x_hi && y_lo <= y_hi)) return;
    const Edge e0 = make_edge(p1, p2), e1 = make_edge(p2, p0), e2 = make_edge(p0, p1);
    // 1/z as a plane over the screen: iz = za x + zb y + zc (barycentric weights E_i / area).
    const float inv_area = 1.f / area;
    // E_i(p) = a_i x + b_i y + c_i with c_i = -(a_i o_x + b_i o_y); only the z-plane uses this form.
    auto c_of = [](const Edge& e) { return -(e.a * e.ox + e.b * e.oy); };
    const float za = (e0.a * p0.iz + e1.a * p1.iz + e2.a * p2.iz) * inv_area;
    const float zb = (e0.b * p0.iz + e1.b * p1.iz + e2.b * p2.iz) * inv_area;
    const float zc = (c_of(e0) * p0.iz + c_of(e1) * p1.iz + c_of(e2) * p2.iz) * inv_area;
    // Keep 1/z within the triangle's range: the plane form rounds, and a far triangle must never
    // come out nearer than it is.
    const float iz_max = std::max({p0.iz, p1.iz, p2.iz}), iz_min = std::min({p0.iz, p1.iz, p2.iz});
    const int xa = int(x_lo), xb = int(x_hi), ya = int(y_lo), yb = int(y_hi);
    const std::size_t w = std::size_t(buf.width);
    for (int y = ya; y <= yb; ++y) {
        const float fy = float(y);
        const float r0 = e0.b * (fy - e0.oy), r1 = e1.b * (fy - e1.oy), r2 = e2.b * (fy - e2.oy);
        const float zr = zb * fy + zc;
        float* PARALLAX_RESTRICT zp = buf.inv_depth.data() + std::size_t(y) * w;
        std::uint32_t* PARALLAX_RESTRICT ip = buf.triangle.data() + std::size_t(y) * w;
        if constexpr (!std::is_same_v<Arch, xsimd::unavailable>) {
            // Whole batches, also past xb (masked off): every pixel of every triangle goes through
            // the same arithmetic, which the shared-edge rule relies on. Buffers carry one batch
            // of padding past the last row.
            using B = xsimd::batch<float, Arch>;
            using U = xsimd::batch<std::uint32_t, Arch>;
            alignas(64) float lane[B::size];
            for (std::size_t i = 0; i < B::size; ++i) lane[i] = float(i);
            const B offs = B::load_aligned(lane);
            const B a0(e0.a), a1(e1.a), a2(e2.a), ox0(e0.ox), ox1(e1.ox), ox2(e2.ox), rr0(r0), rr1(r1), rr2(r2);
            const B zero(0.f), vza(za), vzr(zr), lo(iz_min), hi(iz_max);
            const B last = B(float(xb));
            const auto own0 = B(e0.owns_zero ? 1.f : 0.f) != zero, own1 = B(e1.owns_zero ? 1.f : 0.f) != zero,
                       own2 = B(e2.owns_zero ? 1.f : 0.f) != zero;
            const B fid = xsimd::bitwise_cast<B>(U(id));
            for (int x = xa; x <= xb; x += int(B::size)) {
                const B fx = B(float(x)) + offs;
                const B w0 = xsimd::fma(a0, fx - ox0, rr0), w1 = xsimd::fma(a1, fx - ox1, rr1), w2 = xsimd::fma(a2, fx - ox2, rr2);
                const auto inside = ((w0 > zero) | ((w0 == zero) & own0)) & ((w1 > zero) | ((w1 == zero) & own1)) &
                                    ((w2 > zero) | ((w2 == zero) & own2)) & (fx <= last);
                B iz = xsimd::fma(vza, fx, vzr);
                iz = xsimd::select(iz < lo, lo, iz);  // select, not min/max: GCC 12 warns inside xsimd's AVX-512 min
                iz = xsimd::select(iz > hi, hi, iz);
                const B old = B::load_unaligned(zp + x);
                const auto pass = inside & (iz > old);
                xsimd::select(pass, iz, old).store_unaligned(zp + x);
                // Ids ride through the float blend as bit patterns (a blend never alters bits).
                const B oid = xsimd::bitwise_cast<B>(U::load_unaligned(ip + x));
                xsimd::bitwise_cast<U>(xsimd::select(pass, fid, oid)).store_unaligned(ip + x);
            }
        } else {
            for (int x = xa; x <= xb; ++x) {
                const float fx = float(x);
                const float w0 = e0.a * (fx - e0.ox) + r0;
                const float w1 = e1.a * (fx - e1.ox) + r1;
                const float w2 = e2.a * (fx - e2.ox) + r2;
                const bool inside = (w0 > 0.f || (w0 == 0.f && e0.owns_zero)) && (w1 > 0.f || (w1 == 0.f && e1.owns_zero)) &&
                                    (w2 > 0.f || (w2 == 0.f && e2.owns_zero));
                const float iz = std::clamp(za * fx + zr, iz_min, iz_max);
                if (inside && iz > zp[x]) {
                    zp[x] = iz;
                    ip[x] = id;
                }
            }
        }
    }
}

// Projects a camera-frame point in front of the near plane.
inline ScreenVertex to_screen(const Eigen::Vector3f& p, const Intrinsics& k) noexcept
{
    const float iz = 1.f / p.z();
    return {k.fx * p.x() * iz + k.cx, k.fy * p.y() * iz + k.cy, iz};
}

// Clips a triangle against z = near (Sutherland-Hodgman) and rasterizes the 1 or 2 pieces.
template <class Arch>
inline void clip_and_raster(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c, float near,
                            const Intrinsics& k, std::uint32_t id, RasterBuffers& buf) noexcept
{
    const Eigen::Vector3f in[3] = {a, b, c};
    Eigen::Vector3f out[4];
    int n = 0;
    for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3f& p = in[i];
        const Eigen::Vector3f& q = in[(i + 1) % 3];
        const bool p_in = p.z() > near, q_in = q.z() > near;
        if (p_in) out[n++] = p;
        if (p_in != q_in) {
            // Interpolate from the inside end, so both triangles sharing this edge get the same point.
            const Eigen::Vector3f& s = p_in ? p : q;
            const Eigen::Vector3f& t = p_in ? q : p;
            const float u = (s.z() - near) / (s.z() - t.z());
            Eigen::Vector3f x = s + u * (t - s);
            x.z() = near;
            out[n++] = x;
        }
    }
    if (n < 3) return;
    const ScreenVertex s0 = to_screen(out[0], k);
    ScreenVertex prev = to_screen(out[1], k);
    for (int i = 2; i < n; ++i) {
        const ScreenVertex cur = to_screen(out[i], k);
        raster_triangle<Arch>(s0, prev, cur, id, buf);
        prev = cur;
    }
}

// True when every pixel the object's box could cover already holds a surface nearer than the
// box's nearest point: then nothing of the object can pass the depth test.
inline bool occluded(const Scene::Object& obj, const Eigen::Matrix3f& rt, const Eigen::Vector3f& eye, float near,
                     const Intrinsics& k, const RasterBuffers& buf) noexcept
{
    float z_min = std::numeric_limits<float>::max(), u0 = z_min, v0 = z_min, u1 = -z_min, v1 = -z_min;
    for (int i = 0; i < 8; ++i) {
        const Eigen::Vector3f corner(i & 1 ? obj.box_hi.x() : obj.box_lo.x(), i & 2 ? obj.box_hi.y() : obj.box_lo.y(),
                                     i & 4 ? obj.box_hi.z() : obj.box_lo.z());
        const Eigen::Vector3f p = rt * (corner - eye);
        if (p.z() <= near) return false;  // the box reaches the camera: no bound worth testing
        const ScreenVertex s = to_screen(p, k);
        z_min = std::min(z_min, p.z());
        u0 = std::min(u0, s.x), u1 = std::max(u1, s.x), v0 = std::min(v0, s.y), v1 = std::max(v1, s.y);
    }
    const int xa = std::max(0, int(std::floor(u0))), xb = std::min(k.width - 1, int(std::ceil(u1)));
    const int ya = std::max(0, int(std::floor(v0))), yb = std::min(k.height - 1, int(std::ceil(v1)));
    const float iz = 1.f / z_min;
    for (int y = ya; y <= yb; ++y) {
        const float* row = buf.inv_depth.data() + std::size_t(y) * std::size_t(k.width);
        for (int x = xa; x <= xb; ++x)
            if (!(row[x] > iz)) return false;
    }
    return true;
}

// Fills the visibility buffer (inverse depth and triangle id per sample) for camera pose + intrinsics k.
template <class Arch = xsimd::default_arch>
inline void rasterize(const Scene& scene, const Camera& camera, const Intrinsics& k, RasterBuffers& buf)
{
    buf.resize(k.width, k.height);
    if constexpr (std::is_same_v<Arch, xsimd::unavailable>) {
        std::fill(buf.inv_depth.begin(), buf.inv_depth.end(), 0.f);
        std::fill(buf.triangle.begin(), buf.triangle.end(), Scene::no_triangle);
    } else {  // whole batches (the buffers are padded): as fast as memset, and no rep-stosb per byte under callgrind
        using B = xsimd::batch<float, Arch>;
        using U = xsimd::batch<std::uint32_t, Arch>;
        const std::size_t size = std::size_t(k.width) * std::size_t(k.height);
        const B zero(0.f);
        const U none(Scene::no_triangle);
        for (std::size_t i = 0; i < size; i += B::size) {
            zero.store_unaligned(buf.inv_depth.data() + i);
            none.store_unaligned(buf.triangle.data() + i);
        }
    }
    const std::size_t scratch = scene.max_level_vertices();
    if (buf.camera_vertices.size() < scratch) {
        buf.camera_vertices.resize(scratch);
        buf.screen_vertices.resize(scratch);
    }
    const Eigen::Matrix3f rt = camera.rotation.transpose();
    const Eigen::Vector3f eye = camera.position;
    const float near = camera.near;
    // Side planes of the frustum through the outer pixel edges, as inward unit normals (camera frame).
    const float xl = (-0.5f - k.cx) / k.fx, xr = (float(k.width) - 0.5f - k.cx) / k.fx;
    const float yt = (-0.5f - k.cy) / k.fy, yb = (float(k.height) - 0.5f - k.cy) / k.fy;
    const Eigen::Vector3f planes[4] = {Eigen::Vector3f(1.f, 0.f, -xl).normalized(), Eigen::Vector3f(-1.f, 0.f, xr).normalized(),
                                       Eigen::Vector3f(0.f, 1.f, -yt).normalized(), Eigen::Vector3f(0.f, -1.f, yb).normalized()};
    const auto& positions = scene.positions();
    const auto& triangles = scene.triangles();
    const auto& materials = scene.materials();
    Eigen::Vector3f* PARALLAX_RESTRICT cam = buf.camera_vertices.data();
    ScreenVertex* PARALLAX_RESTRICT scr = buf.screen_vertices.data();
    // Objects in view, nearest first, so near obstacles hide far ones before those are drawn.
    buf.order.clear();
    const auto& objects = scene.objects();
    for (std::uint32_t o = 0; o < objects.size(); ++o) {
        const auto& obj = objects[o];
        const Eigen::Vector3f c = rt * (obj.centre - eye);
        if (c.z() + obj.radius <= near) continue;
        bool outside = false;
        for (const auto& pl : planes) outside |= pl.dot(c) < -obj.radius;
        if (outside) continue;
        const Eigen::Vector3f gap = (obj.box_lo - eye).cwiseMax(eye - obj.box_hi).cwiseMax(0.f);
        buf.order.emplace_back(gap.norm(), o);
    }
    std::sort(buf.order.begin(), buf.order.end());
    for (const auto& [distance, o] : buf.order) {
        const auto& obj = objects[o];
        const Eigen::Vector3f c = rt * (obj.centre - eye);
        if (distance > 0.f && occluded(obj, rt, eye, near, k, buf)) continue;
        // Level of detail from the projected radius of the bounding sphere.
        const float pixels = obj.radius * k.fx / std::max(c.norm(), 1e-3f);
        const Scene::Range* lod = &scene.lods()[obj.lod_begin];
        for (std::uint32_t l = 0; l + 1 < obj.lod_count && lod->min_pixels > pixels; ++l) ++lod;
        const bool may_clip = c.z() - obj.radius <= near;
        const bool two_sided = materials[obj.material].two_sided;
        for (std::uint32_t v = 0; v < lod->vertex_count; ++v) {
            const Eigen::Vector3f p = rt * (positions[lod->vertex_begin + v] - eye);
            cam[v] = p;
            if (p.z() > near) scr[v] = to_screen(p, k);
        }
        const std::uint32_t vb = lod->vertex_begin;
        for (std::uint32_t t = lod->triangle_begin, te = t + lod->triangle_count; t < te; ++t) {
            const auto& tri = triangles[t];
            // Back face: the front normal points away from the eye.
            if (!two_sided && tri.normal.dot(positions[tri.v[0]] - eye) >= 0.f) continue;
            const std::uint32_t i0 = tri.v[0] - vb, i1 = tri.v[1] - vb, i2 = tri.v[2] - vb;
            if (may_clip) {
                const int inside = int(cam[i0].z() > near) + int(cam[i1].z() > near) + int(cam[i2].z() > near);
                if (inside == 0) continue;
                if (inside < 3) {
                    clip_and_raster<Arch>(cam[i0], cam[i1], cam[i2], near, k, t, buf);
                    continue;
                }
            }
            raster_triangle<Arch>(scr[i0], scr[i1], scr[i2], t, buf);
        }
    }
}

inline Eigen::Vector3f sky_colour(const Lighting& light, const Eigen::Vector3f& dir) noexcept
{
    const float up = std::clamp(dir.z() / dir.norm(), 0.f, 1.f);
    return light.sky_horizon + std::sqrt(up) * (light.sky_zenith - light.sky_horizon);
}

// Colour of a visible sample: material at the world point, Lambert + ambient.
inline Eigen::Vector3f shade_sample(const Scene& scene, std::uint32_t id, const Eigen::Vector3f& p,
                                    const Eigen::Vector3f& view, float footprint) noexcept
{
    const auto& tri = scene.triangles()[id];
    const Material& mat = scene.materials()[tri.material];
    Eigen::Vector3f n = tri.normal;
    if (tri.smooth) {
        const auto& nrm = scene.normals();
        const Eigen::Vector3f ep = p - scene.positions()[tri.v[0]];
        const float b1 = std::clamp(tri.g1.dot(ep), 0.f, 1.f);
        const float b2 = std::clamp(tri.g2.dot(ep), 0.f, 1.f - b1);
        n = ((1.f - b1 - b2) * nrm[tri.v[0]] + b1 * nrm[tri.v[1]] + b2 * nrm[tri.v[2]]).normalized();
    }
    if (mat.two_sided && n.dot(view) > 0.f) n = -n;
    const Lighting& light = scene.lighting;
    const Eigen::Vector3f lit = light.ambient + std::max(0.f, n.dot(light.sun_direction)) * light.sun_colour;
    return mat.albedo(p, n, footprint).cwiseProduct(lit);
}

// src[index] per lane. xsimd 8's batch::gather names two template arguments, which its AVX2 and
// AVX-512 float gathers (one each) cannot take, so it always falls back to lane-by-lane inserts;
// the arch kernels are called directly here, and other archs load lane by lane.
template <class Arch>
inline xsimd::batch<float, Arch> gather(const float* src, const xsimd::batch<std::int32_t, Arch>& index) noexcept
{
    if constexpr (std::is_base_of_v<xsimd::avx512f, Arch> || std::is_base_of_v<xsimd::avx2, Arch>) {
        return xsimd::kernel::gather<Arch>(src, index, Arch{});
    } else {
        using B = xsimd::batch<float, Arch>;
        alignas(64) std::int32_t at[B::size];
        alignas(64) float v[B::size];
        index.store_aligned(at);
        for (std::size_t i = 0; i < B::size; ++i) v[i] = src[at[i]];
        return B::load_aligned(v);
    }
}

inline std::uint8_t to_byte(float c) noexcept { return std::uint8_t(std::clamp(c, 0.f, 1.f) * 255.f + 0.5f); }

// What shading needs of the frame: camera, rays and the texture footprint.
struct ShadeFrame {
    Eigen::Vector3f eye;
    Eigen::Matrix3f rotation;  // world from camera
    Eigen::Vector3f step;      // world ray change per raster column (unit depth)
    float cx, cy, fx, fy;      // raster intrinsics
    float inv_f;               // metres per output pixel at unit depth
};

// Both shading paths start here: depth z = 1 / inverse depth (1 / 0 = +inf: sky) and the world
// point eye + z ray of each sample, ray = ray0 + i step (plain loops the compiler vectorizes).
// Returns ray0, the (unnormalised) ray of sample 0, which shading needs again.
inline Eigen::Vector3f span_depth_and_points(const ShadeFrame& f, const RasterBuffers& buf, int y, int x0, int n, ShadedSpan& out) noexcept
{
    const float* PARALLAX_RESTRICT iz = buf.inv_depth.data() + std::size_t(y) * std::size_t(buf.width) + std::size_t(x0);
    for (int i = 0; i < n; ++i) out.z[i] = 1.f / iz[i];
    const Eigen::Vector3f ray0 = f.rotation * Eigen::Vector3f((float(x0) - f.cx) / f.fx, (float(y) - f.cy) / f.fy, 1.f);
    const float ex = f.eye.x(), ey = f.eye.y(), ez = f.eye.z(), rx = ray0.x(), ry = ray0.y(), rz = ray0.z();
    const float sx = f.step.x(), sy = f.step.y(), sz = f.step.z();
    for (int i = 0; i < n; ++i) {
        const float fi = float(i), z = out.z[i];
        out.px[i] = ex + z * (rx + fi * sx);
        out.py[i] = ey + z * (ry + fi * sy);
        out.pz[i] = ez + z * (rz + fi * sz);
    }
    return ray0;
}

// shade_span's scalar reference: per-sample classification, the noise samples compacted into one
// fractal_noise_span call.
template <class Arch>
inline void shade_span_reference(const Scene& scene, const ShadeFrame& f, const RasterBuffers& buf, int y, int x0, int n,
                                 ShadedSpan& out) noexcept
{
    const Eigen::Vector3f ray0 = span_depth_and_points(f, buf, y, x0, n, out);
    const std::uint32_t* PARALLAX_RESTRICT ids = buf.triangle.data() + std::size_t(y) * std::size_t(buf.width) + std::size_t(x0);
    const Lighting& light = scene.lighting;
    const auto& triangles = scene.triangles();
    const auto& materials = scene.materials();
    const auto& positions = scene.positions();
    const auto& normals = scene.normals();
    // Per-triangle constants, reused while the row stays on one triangle (most neighbours do).
    std::uint32_t last = Scene::no_triangle;
    const Scene::Triangle* tri = nullptr;
    const Material* mat = nullptr;
    bool per_sample = false;  // smooth or two-sided: the normal (and so lighting) varies per sample
    const float* axis_s = out.px;
    const float* axis_t = out.py;
    float inv_scale = 1.f;
    Eigen::Vector3f lit1, lit2, delta;  // colour and colour2 under this triangle's light, their difference
    auto light_normal = [&](const Eigen::Vector3f& nrm) {
        const float ax = std::abs(nrm.x()), ay = std::abs(nrm.y()), az = std::abs(nrm.z());
        if (az >= ax && az >= ay) axis_s = out.px, axis_t = out.py;
        else if (ay >= ax) axis_s = out.px, axis_t = out.pz;
        else axis_s = out.py, axis_t = out.pz;
        const Eigen::Vector3f lit = light.ambient + std::max(0.f, nrm.dot(light.sun_direction)) * light.sun_colour;
        lit1 = mat->colour.cwiseProduct(lit);
        lit2 = mat->colour2.cwiseProduct(lit);
        delta = lit1 - lit2;
    };
    std::size_t nn = 0;
    for (int i = 0; i < n; ++i) {
        const std::uint32_t id = ids[i];
        if (id == Scene::no_triangle) {
            const Eigen::Vector3f c = sky_colour(light, ray0 + float(i) * f.step);
            out.r[i] = c.x(), out.g[i] = c.y(), out.b[i] = c.z();
            continue;
        }
        if (id != last) {
            last = id;
            tri = &triangles[id];
            mat = &materials[tri->material];
            per_sample = tri->smooth || mat->two_sided;
            inv_scale = 1.f / mat->scale;
            if (!per_sample) light_normal(tri->normal);
        }
        if (per_sample) {
            Eigen::Vector3f nrm = tri->normal;
            if (tri->smooth) {
                const Eigen::Vector3f ep = Eigen::Vector3f(out.px[i], out.py[i], out.pz[i]) - positions[tri->v[0]];
                const float b1 = std::clamp(tri->g1.dot(ep), 0.f, 1.f);
                const float b2 = std::clamp(tri->g2.dot(ep), 0.f, 1.f - b1);
                nrm = ((1.f - b1 - b2) * normals[tri->v[0]] + b1 * normals[tri->v[1]] + b2 * normals[tri->v[2]]).normalized();
            }
            if (mat->two_sided && nrm.dot(ray0 + float(i) * f.step) > 0.f) nrm = -nrm;
            light_normal(nrm);
        }
        const Eigen::Vector3f* c = &lit1;
        if (mat->texture == Texture::checker) {
            const float s = axis_s[i] * inv_scale, t = axis_t[i] * inv_scale;
            if ((std::int64_t(std::floor(s)) + std::int64_t(std::floor(t))) & 1) c = &lit2;
        } else if (mat->texture == Texture::noise) {
            c = &lit2;
            out.ns[nn] = axis_s[i] * inv_scale;
            out.nt[nn] = axis_t[i] * inv_scale;
            out.nseed[nn] = mat->seed;
            out.noct[nn] = float(mat->octaves);
            out.nscale[nn] = mat->scale;
            out.nfp2[nn] = 2.f * (out.z[i] * f.inv_f);
            out.ndr[nn] = delta.x(), out.ndg[nn] = delta.y(), out.ndb[nn] = delta.z();
            out.ndst[nn] = std::uint32_t(i);
            ++nn;
        }
        out.r[i] = c->x(), out.g[i] = c->y(), out.b[i] = c->z();
    }
    if (nn == 0) return;
    for (std::size_t k = nn; k < ((nn + 15) & ~std::size_t(15)); ++k) {  // defined values in the padding lanes
        out.ns[k] = out.nt[k] = out.nfp2[k] = 0.f;
        out.noct[k] = out.nscale[k] = 1.f;
        out.nseed[k] = 0;
    }
    fractal_noise_span<Arch>(out.ns, out.nt, out.nseed, out.noct, out.nscale, out.nfp2, out.nw, nn);
    for (std::size_t k = 0; k < nn; ++k) {
        const std::uint32_t i = out.ndst[k];
        const float w = out.nw[k];
        out.r[i] += w * out.ndr[k];
        out.g[i] += w * out.ndg[k];
        out.b[i] += w * out.ndb[k];
    }
}

// Shades raster samples (x0 .. x0 + n - 1, y) into `out` (n <= span_samples); the same results as
// shade_sample per sample, up to rounding (lighting is folded into the colours before the blend).
// The scalar part walks runs of one triangle and stores that triangle's constants for the run's
// samples with a few vector stores (per sample only where the normal varies); texture, noise, sky
// and blend then run over the whole span in batches.
template <class Arch>
inline void shade_span(const Scene& scene, const ShadeFrame& f, const RasterBuffers& buf, int y, int x0, int n,
                       ShadedSpan& out) noexcept
{
    if constexpr (std::is_same_v<Arch, xsimd::unavailable>) {
        shade_span_reference<Arch>(scene, f, buf, y, x0, n, out);
    } else {
        using B = xsimd::batch<float, Arch>;
        using U = xsimd::batch<std::uint32_t, Arch>;
        using I = xsimd::batch<std::int32_t, Arch>;
        static_assert(B::size <= 16, "parallax::render::shade_span: batches wider than 16 lanes overrun the padding");
        const Eigen::Vector3f ray0 = span_depth_and_points(f, buf, y, x0, n, out);
        const std::uint32_t* PARALLAX_RESTRICT ids = buf.triangle.data() + std::size_t(y) * std::size_t(buf.width) + std::size_t(x0);
        const Lighting& light = scene.lighting;
        const auto& triangles = scene.triangles();
        const auto& materials = scene.materials();
        // Constants of the last triangle seen, kept across the sky or other triangles between runs.
        std::uint32_t last = Scene::no_triangle;
        const Scene::Triangle* tri = nullptr;
        const Material* mat = nullptr;
        bool per_sample = false;  // smooth or two-sided: the normal (and so lighting) varies per sample
        float axis = 0.f, inv_scale = 1.f, cell = 1.f, octaves = 0.f, checker = 0.f;
        std::uint32_t seed = 0;
        Eigen::Vector3f lit1, lit2;
        auto light_normal = [&](const Eigen::Vector3f& nrm) {
            const float ax = std::abs(nrm.x()), ay = std::abs(nrm.y()), az = std::abs(nrm.z());
            axis = (az >= ax && az >= ay) ? 0.f : (ay >= ax ? 1.f : 2.f);
            const Eigen::Vector3f lit = light.ambient + std::max(0.f, nrm.dot(light.sun_direction)) * light.sun_colour;
            lit1 = mat->colour.cwiseProduct(lit);
            lit2 = mat->colour2.cwiseProduct(lit);
        };
        for (int i0 = 0; i0 < n;) {
            const std::uint32_t id = ids[i0];
            int i1 = i0 + 1;
            while (i1 < n && ids[i1] == id) ++i1;
            if (id == Scene::no_triangle) {  // sky: its lanes' constants are never read
                i0 = i1;
                continue;
            }
            if (id != last) {
                last = id;
                tri = &triangles[id];
                mat = &materials[tri->material];
                per_sample = !tri->smooth && mat->two_sided;
                inv_scale = 1.f / mat->scale;
                cell = mat->scale;
                octaves = mat->texture == Texture::noise ? float(mat->octaves) : 0.f;
                checker = mat->texture == Texture::checker ? 1.f : 0.f;
                seed = mat->seed;
                if (!per_sample && !tri->smooth) light_normal(tri->normal);
            }
            // Whole batches from i0: what spills past i1 is overwritten by the next run or lies in the padding.
            {
                const B vi(inv_scale), vc(cell), vo(octaves), vk(checker);
                const U vs(seed);
                for (int k = i0; k < i1; k += int(B::size)) {
                    vi.store_unaligned(out.inv_scale + k);
                    vc.store_unaligned(out.cell + k);
                    vo.store_unaligned(out.octaves + k);
                    vk.store_unaligned(out.checker + k);
                    vs.store_unaligned(out.seed + k);
                }
            }
            if (tri->smooth) {
                const B one(1.f), vt(mat->two_sided ? 1.f : 0.f);
                const I vr(std::int32_t(id * Scene::smooth_record_size)), vm(std::int32_t(tri->material * 6));
                for (int k = i0; k < i1; k += int(B::size)) {
                    one.store_unaligned(out.smooth + k);
                    vt.store_unaligned(out.two_sided + k);
                    vr.store_unaligned(out.record + k);
                    vm.store_unaligned(out.colours + k);
                }
            } else if (!per_sample) {
                const B va(axis), r1(lit1.x()), g1(lit1.y()), b1(lit1.z()), r2(lit2.x()), g2(lit2.y()), b2(lit2.z());
                for (int k = i0; k < i1; k += int(B::size)) {
                    B(0.f).store_unaligned(out.smooth + k);
                    va.store_unaligned(out.axis + k);
                    r1.store_unaligned(out.l1r + k), g1.store_unaligned(out.l1g + k), b1.store_unaligned(out.l1b + k);
                    r2.store_unaligned(out.l2r + k), g2.store_unaligned(out.l2g + k), b2.store_unaligned(out.l2b + k);
                }
            } else {  // flat and two-sided: lit on the side seen
                for (int i = i0; i < i1; ++i) {
                    Eigen::Vector3f nrm = tri->normal;
                    if (nrm.dot(ray0 + float(i) * f.step) > 0.f) nrm = -nrm;
                    light_normal(nrm);
                    out.smooth[i] = 0.f;
                    out.axis[i] = axis;
                    out.l1r[i] = lit1.x(), out.l1g[i] = lit1.y(), out.l1b[i] = lit1.z();
                    out.l2r[i] = lit2.x(), out.l2g[i] = lit2.y(), out.l2b[i] = lit2.z();
                }
            }
            i0 = i1;
        }
        alignas(64) float lane[B::size];
        for (std::size_t i = 0; i < B::size; ++i) lane[i] = float(i);
        const B offs = B::load_aligned(lane);
        const float* records = scene.smooth_records().data();
        const float* colour_table = scene.material_colours().data();
        const B zero(0.f), one(1.f), two(2.f), inf(std::numeric_limits<float>::infinity()), inv_f(f.inv_f);
        for (int i = 0; i < n; i += int(B::size)) {
            const B z = B::load_aligned(out.z + i);
            const auto sky = z == inf;
            B r = zero, g = zero, b = zero;
            if (!xsimd::all(sky)) {
                B code = B::load_aligned(out.axis + i);
                const B px = B::load_aligned(out.px + i), py = B::load_aligned(out.py + i), pz = B::load_aligned(out.pz + i);
                B r1 = B::load_aligned(out.l1r + i), g1 = B::load_aligned(out.l1g + i), b1 = B::load_aligned(out.l1b + i);
                B r2 = B::load_aligned(out.l2r + i), g2 = B::load_aligned(out.l2g + i), b2 = B::load_aligned(out.l2b + i);
                const auto smooth = (B::load_aligned(out.smooth + i) != zero) & !sky;
                if (xsimd::any(smooth)) {
                    // shade_sample's interpolated normal, lane by lane from the gathered triangle records.
                    const I rec = xsimd::select(xsimd::bool_cast(smooth), I::load_aligned(out.record + i), I(0));
                    const I col = xsimd::select(xsimd::bool_cast(smooth), I::load_aligned(out.colours + i), I(0));
                    auto field = [&](int k) { return gather<Arch>(records, rec + I(k)); };
                    const B ex = px - field(0), ey = py - field(1), ez = pz - field(2);
                    B w1 = xsimd::fma(field(5), ez, xsimd::fma(field(4), ey, field(3) * ex));
                    w1 = xsimd::select(w1 > zero, w1, zero);
                    w1 = xsimd::select(w1 < one, w1, one);
                    B w2 = xsimd::fma(field(8), ez, xsimd::fma(field(7), ey, field(6) * ex));
                    const B w2_hi = one - w1;
                    w2 = xsimd::select(w2 > zero, w2, zero);
                    w2 = xsimd::select(w2 < w2_hi, w2, w2_hi);
                    const B w0 = one - w1 - w2;
                    B nx = xsimd::fma(w2, field(15), xsimd::fma(w1, field(12), w0 * field(9)));
                    B ny = xsimd::fma(w2, field(16), xsimd::fma(w1, field(13), w0 * field(10)));
                    B nz = xsimd::fma(w2, field(17), xsimd::fma(w1, field(14), w0 * field(11)));
                    const B nn = xsimd::fma(nz, nz, xsimd::fma(ny, ny, nx * nx));
                    const B inv_len = xsimd::select(nn > zero, one / xsimd::sqrt(nn), one);
                    nx *= inv_len, ny *= inv_len, nz *= inv_len;
                    {  // two-sided: lit on the side seen
                        const B fi = B(float(i)) + offs;
                        const B dx = xsimd::fma(fi, B(f.step.x()), B(ray0.x())), dy = xsimd::fma(fi, B(f.step.y()), B(ray0.y())),
                                dz = xsimd::fma(fi, B(f.step.z()), B(ray0.z()));
                        const auto flip = (B::load_aligned(out.two_sided + i) != zero) & (xsimd::fma(nz, dz, xsimd::fma(ny, dy, nx * dx)) > zero);
                        nx = xsimd::select(flip, -nx, nx), ny = xsimd::select(flip, -ny, ny), nz = xsimd::select(flip, -nz, nz);
                    }
                    const B ax = xsimd::abs(nx), ay = xsimd::abs(ny), az = xsimd::abs(nz);
                    const B sc = xsimd::select((az >= ax) & (az >= ay), zero, xsimd::select(ay >= ax, one, two));
                    B d = xsimd::fma(nz, B(light.sun_direction.z()), xsimd::fma(ny, B(light.sun_direction.y()), nx * B(light.sun_direction.x())));
                    d = xsimd::select(d > zero, d, zero);
                    const B lr = xsimd::fma(d, B(light.sun_colour.x()), B(light.ambient.x()));
                    const B lg = xsimd::fma(d, B(light.sun_colour.y()), B(light.ambient.y()));
                    const B lb = xsimd::fma(d, B(light.sun_colour.z()), B(light.ambient.z()));
                    auto colour = [&](int k) { return gather<Arch>(colour_table, col + I(k)); };
                    code = xsimd::select(smooth, sc, code);
                    r1 = xsimd::select(smooth, colour(0) * lr, r1), g1 = xsimd::select(smooth, colour(1) * lg, g1);
                    b1 = xsimd::select(smooth, colour(2) * lb, b1);
                    r2 = xsimd::select(smooth, colour(3) * lr, r2), g2 = xsimd::select(smooth, colour(4) * lg, g2);
                    b2 = xsimd::select(smooth, colour(5) * lb, b2);
                }
                const B inv = B::load_aligned(out.inv_scale + i);
                const B s = xsimd::select(code == two, py, px) * inv, t = xsimd::select(code == zero, py, pz) * inv;
                const I parity = (xsimd::to_int(xsimd::floor(s)) + xsimd::to_int(xsimd::floor(t))) & I(1);
                const auto odd = xsimd::bool_cast(parity != I(0)) & (B::load_aligned(out.checker + i) != zero);
                r = xsimd::select(odd, r2, r1), g = xsimd::select(odd, g2, g1), b = xsimd::select(odd, b2, b1);
                const B oct = B::load_aligned(out.octaves + i);
                const auto noisy = (oct > zero) & !sky;
                if (xsimd::any(noisy)) {
                    const B w = fractal_noise_batch<Arch>(s, t, U::load_aligned(out.seed + i), oct, B::load_aligned(out.cell + i),
                                                          two * (z * inv_f));
                    r = xsimd::select(noisy, xsimd::fma(w, r1 - r2, r2), r);
                    g = xsimd::select(noisy, xsimd::fma(w, g1 - g2, g2), g);
                    b = xsimd::select(noisy, xsimd::fma(w, b1 - b2, b2), b);
                }
            }
            if (xsimd::any(sky)) {
                const B fi = B(float(i)) + offs;
                const B dx = xsimd::fma(fi, B(f.step.x()), B(ray0.x())), dy = xsimd::fma(fi, B(f.step.y()), B(ray0.y())),
                        dz = xsimd::fma(fi, B(f.step.z()), B(ray0.z()));
                B up = dz / xsimd::sqrt(xsimd::fma(dz, dz, xsimd::fma(dy, dy, dx * dx)));
                up = xsimd::select(up > zero, up, zero);  // select, not min/max, as in raster_triangle
                up = xsimd::select(up < one, up, one);
                const B q = xsimd::sqrt(up);
                const Eigen::Vector3f& h = light.sky_horizon;
                const Eigen::Vector3f d = light.sky_zenith - light.sky_horizon;
                r = xsimd::select(sky, xsimd::fma(q, B(d.x()), B(h.x())), r);
                g = xsimd::select(sky, xsimd::fma(q, B(d.y()), B(h.y())), g);
                b = xsimd::select(sky, xsimd::fma(q, B(d.z()), B(h.z())), b);
            }
            r.store_aligned(out.r + i), g.store_aligned(out.g + i), b.store_aligned(out.b + i);
        }
    }
}

// The span's colours as RGB8 (to_byte per channel), interleaved into px.
template <class Arch>
inline void to_bytes(ShadedSpan& sp, int n, std::uint8_t* PARALLAX_RESTRICT px) noexcept
{
    if constexpr (std::is_same_v<Arch, xsimd::unavailable>) {
        for (int i = 0; i < n; ++i, px += 3) {
            px[0] = to_byte(sp.r[i]);
            px[1] = to_byte(sp.g[i]);
            px[2] = to_byte(sp.b[i]);
        }
    } else {
        using B = xsimd::batch<float, Arch>;
        const B zero(0.f), one(1.f), full(255.f), half(0.5f);
        auto q = [&](const float* c, std::int32_t* out, std::size_t i) {
            B v = B::load_aligned(c + i);
            v = xsimd::select(v > zero, v, zero);  // select, not min/max, as in raster_triangle
            v = xsimd::select(v < one, v, one);
            xsimd::to_int(xsimd::fma(v, full, half)).store_aligned(out + i);
        };
        for (std::size_t i = 0; i < std::size_t(n); i += B::size) q(sp.r, sp.qr, i), q(sp.g, sp.qg, i), q(sp.b, sp.qb, i);
        for (int i = 0; i < n; ++i, px += 3) {
            px[0] = std::uint8_t(sp.qr[i]);
            px[1] = std::uint8_t(sp.qg[i]);
            px[2] = std::uint8_t(sp.qb[i]);
        }
    }
}

template <class Arch>
inline void render_frame(const Scene& scene, const Camera& camera, RenderTarget& target, const RenderOptions& options)
{
    const Intrinsics& k = camera.intrinsics;
    target.resize(k.width, k.height);
    const int ss = options.supersample ? 2 : 1;
    // Sample (i, j) of pixel (x, y) sits at (x - 1/4 + i/2, y - 1/4 + j/2): raster pixel X = 2u + 1/2.
    Intrinsics rk = k;
    if (ss == 2) rk = {2 * k.width, 2 * k.height, 2.f * k.fx, 2.f * k.fy, 2.f * k.cx + 0.5f, 2.f * k.cy + 0.5f};
    RasterBuffers& buf = target.raster;
    rasterize<Arch>(scene, camera, rk, buf);

    const ShadeFrame f{camera.position, camera.rotation, Eigen::Vector3f(camera.rotation.col(0) / rk.fx), rk.cx, rk.cy, rk.fx,
                       rk.fy, 1.f / k.fx};  // the footprint is per output pixel
    if (buf.spans.size() < 2) buf.spans.resize(2);  // zeroed once, so the lanes SIMD reads past n hold numbers
    ShadedSpan* span = buf.spans.data();
    const int chunk = int(span_samples) / ss;  // output pixels per span
    for (int y = 0; y < k.height; ++y)
        for (int x0 = 0; x0 < k.width; x0 += chunk) {
            const int n = std::min(chunk, k.width - x0);
            const std::size_t o = std::size_t(y) * std::size_t(k.width) + std::size_t(x0);
            std::uint8_t* px = target.rgb.data() + 3 * o;
            if (ss == 1) {  // the RL path: one sample per pixel
                ShadedSpan& sp = span[0];
                shade_span<Arch>(scene, f, buf, y, x0, n, sp);
                std::copy(sp.z, sp.z + n, target.depth.data() + o);
                to_bytes<Arch>(sp, n, px);
                continue;
            }
            shade_span<Arch>(scene, f, buf, 2 * y, 2 * x0, 2 * n, span[0]);
            shade_span<Arch>(scene, f, buf, 2 * y + 1, 2 * x0, 2 * n, span[1]);
            const ShadedSpan &a = span[0], &b = span[1];
            for (int i = 0; i < n; ++i, px += 3) {
                const int s0 = 2 * i, s1 = 2 * i + 1;
                // Colours are the mean of the four samples, depth the nearest (+inf only if all are sky).
                px[0] = to_byte(0.25f * ((a.r[s0] + a.r[s1]) + (b.r[s0] + b.r[s1])));
                px[1] = to_byte(0.25f * ((a.g[s0] + a.g[s1]) + (b.g[s0] + b.g[s1])));
                px[2] = to_byte(0.25f * ((a.b[s0] + a.b[s1]) + (b.b[s0] + b.b[s1])));
                target.depth[o + std::size_t(i)] = std::min(std::min(a.z[s0], a.z[s1]), std::min(b.z[s0], b.z[s1]));
            }
        }
}

}  // namespace detail

// Renders `scene` seen by `camera` into `target` (resized to the camera's resolution if needed).
inline void draw(const Scene& scene, const Camera& camera, RenderTarget& target, const RenderOptions& options = {})
{
    detail::render_frame<xsimd::default_arch>(scene, camera, target, options);
}

// The old name, kept for one release: `render::render` read as the namespace under `using namespace parallax`.
[[deprecated("parallax::render::render is renamed parallax::render::draw; the old name goes in the next release")]]
inline void render(const Scene& scene, const Camera& camera, RenderTarget& target, const RenderOptions& options = {})
{
    draw(scene, camera, target, options);
}

}  // namespace parallax::render
