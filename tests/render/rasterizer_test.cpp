// Depth and coverage against analytic ray casting written here, projection, culling, clipping,
// watertightness, SIMD vs scalar path, determinism.
#include "parallax/render/rasterizer.hpp"
#include "parallax/core/random.hpp"
#include "parallax/render/primitives.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

using namespace parallax::render;
namespace detail = parallax::render::detail;

namespace {
constexpr float inf = std::numeric_limits<float>::infinity();

// The analytic scene: floor z = 0 (|x|, |y| <= 50), a sphere and a capped cylinder.
struct Analytic {
    Eigen::Vector3f sphere_c{6.f, 1.5f, 1.5f};
    float sphere_r = 1.f;
    Eigen::Vector3f cyl_base{5.f, -1.6f, 0.f};
    float cyl_r = 0.5f, cyl_h = 3.f;

    // Nearest hit along o + t d (t > 0): returns {t, object} with object 0 = none, 1 floor, 2 sphere, 3 cylinder.
    std::pair<float, int> cast(const Eigen::Vector3f& o, const Eigen::Vector3f& d) const
    {
        float best = inf;
        int obj = 0;
        if (d.z() < 0.f) {
            const float t = -o.z() / d.z();
            const Eigen::Vector3f p = o + t * d;
            if (std::abs(p.x()) <= 50.f && std::abs(p.y()) <= 50.f && t < best) best = t, obj = 1;
        }
        {
            const Eigen::Vector3f oc = o - sphere_c;
            const float a = d.dot(d), b = 2.f * oc.dot(d), c = oc.dot(oc) - sphere_r * sphere_r;
            const float disc = b * b - 4.f * a * c;
            if (disc >= 0.f) {
                const float t = (-b - std::sqrt(disc)) / (2.f * a);
                if (t > 0.f && t < best) best = t, obj = 2;
            }
        }
        {
            const Eigen::Vector2f oc(o.x() - cyl_base.x(), o.y() - cyl_base.y()), dd(d.x(), d.y());
            const float a = dd.dot(dd), b = 2.f * oc.dot(dd), c = oc.dot(oc) - cyl_r * cyl_r;
            const float disc = b * b - 4.f * a * c;
            if (disc >= 0.f && a > 0.f) {
                const float t = (-b - std::sqrt(disc)) / (2.f * a);
                const float z = o.z() + t * d.z();
                if (t > 0.f && z >= 0.f && z <= cyl_h && t < best) best = t, obj = 3;
            }
            if (d.z() != 0.f) {  // top cap
                const float t = (cyl_h - o.z()) / d.z();
                const Eigen::Vector3f p = o + t * d;
                if (t > 0.f && Eigen::Vector2f(p.x() - cyl_base.x(), p.y() - cyl_base.y()).norm() <= cyl_r && t < best) best = t, obj = 3;
            }
        }
        return {best, obj};
    }
};

// Finely tessellated meshes of the analytic scene; objects are added in the order floor, sphere, cylinder.
Scene make_scene(const Analytic& a)
{
    Scene s;
    s.add(make_plane(100.f, 100.f, 4), Material::checker({0.8f, 0.8f, 0.8f}, {0.3f, 0.3f, 0.3f}, 1.f));
    s.add(make_sphere(a.sphere_r, 96, 192).translate(a.sphere_c), Material::solid({0.2f, 0.7f, 0.2f}));
    s.add(make_cylinder(a.cyl_r, a.cyl_h, 256).translate(a.cyl_base), Material::solid({0.8f, 0.1f, 0.1f}));
    return s;
}
// Object (1-based, 0 = none) owning triangle `id`.
int object_of(const Scene& s, std::uint32_t id)
{
    if (id == Scene::no_triangle) return 0;
    for (std::size_t o = 0; o < s.objects().size(); ++o) {
        const auto& obj = s.objects()[o];
        for (std::uint32_t l = 0; l < obj.lod_count; ++l) {
            const auto& r = s.lods()[obj.lod_begin + l];
            if (id >= r.triangle_begin && id < r.triangle_begin + r.triangle_count) return int(o) + 1;
        }
    }
    return -1;
}
}  // namespace

TEST_CASE("render: depth and coverage match analytic ray casting")
{
    const Analytic a;
    const Scene scene = make_scene(a);
    for (int trial = 0; trial < 2; ++trial) {
        Camera cam = Camera::from_hfov(64, 48, 91.f);
        if (trial == 0) cam.look_at({0.f, 0.f, 1.5f}, {10.f, 0.f, 1.2f});
        else cam.look_at({1.f, -3.f, 2.5f}, {5.5f, 0.f, 0.8f});  // looking down: floor crosses the near plane
        RenderTarget t;
        draw(scene, cam, t);
        const int w = cam.intrinsics.width, h = cam.intrinsics.height;
        std::vector<int> truth(std::size_t(w * h)), drawn(std::size_t(w * h));
        std::vector<float> truth_depth(std::size_t(w * h));
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const Eigen::Vector3f d = cam.rotation * cam.ray_camera(float(x), float(y));  // unit camera z
                const auto [tt, obj] = a.cast(cam.position, d);
                truth[std::size_t(y * w + x)] = obj;
                truth_depth[std::size_t(y * w + x)] = tt;  // along d, which has unit depth: tt is the depth
                drawn[std::size_t(y * w + x)] = object_of(scene, t.raster.triangle[std::size_t(y * w + x)]);
            }
        int interior = 0, interior_bad = 0, mismatches = 0, far_mismatches = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t i = std::size_t(y * w + x);
                bool same = true, near_drawn = false;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int xx = std::clamp(x + dx, 0, w - 1), yy = std::clamp(y + dy, 0, h - 1);
                        same &= truth[std::size_t(yy * w + xx)] == truth[i];
                        near_drawn |= truth[std::size_t(yy * w + xx)] == drawn[i];
                    }
                if (drawn[i] != truth[i]) {
                    ++mismatches;
                    if (!near_drawn) ++far_mismatches;  // coverage off by more than one pixel
                }
                if (same) {
                    ++interior;
                    const float z = t.depth_at(x, y);
                    if (truth[i] == 0) interior_bad += !(z == inf);
                    else interior_bad += !(drawn[i] == truth[i] && std::abs(z - truth_depth[i]) <= 0.01f * truth_depth[i]);
                }
            }
        INFO("trial " << trial << ": " << mismatches << " silhouette mismatches");
        CHECK(interior > w * h / 2);
        CHECK(interior_bad == 0);
        CHECK(far_mismatches == 0);
        CHECK(mismatches < w * h / 50);
    }
}

TEST_CASE("render: a projected world point lands on the pixel where it is drawn")
{
    Camera cam = Camera::from_hfov(64, 64, 91.f);
    cam.look_at({-1.f, 0.5f, 2.f}, {8.f, -1.f, 1.f});
    parallax::Rng rng(3);
    RenderTarget t;
    for (int k = 0; k < 20; ++k) {
        const Eigen::Vector3f p(rng.uniform(3.f, 9.f), rng.uniform(-3.f, 3.f), rng.uniform(0.f, 3.f));
        const auto uvz = cam.project(p);
        REQUIRE(uvz.has_value());
        if (uvz->x() < 2 || uvz->x() > 61 || uvz->y() < 2 || uvz->y() > 61) continue;
        // A tiny cube around p covers about one pixel: the covered pixels' centroid must be p's projection.
        const float s = 0.6f * uvz->z() / cam.intrinsics.fx;  // 0.6 px across
        Scene scene;
        scene.add(make_box({s, s, s}).translate(p - Eigen::Vector3f(0.f, 0.f, 0.5f * s)), Material::solid({1.f, 1.f, 1.f}));
        draw(scene, cam, t);
        const int ex = int(std::lround(uvz->x())), ey = int(std::lround(uvz->y()));
        int covered = 0;
        for (int y = 0; y < 64; ++y)
            for (int x = 0; x < 64; ++x)
                if (std::isfinite(t.depth_at(x, y))) {
                    ++covered;
                    CHECK(std::abs(x - ex) <= 1);
                    CHECK(std::abs(y - ey) <= 1);
                }
        // A pixel centre within 0.2 px of p is inside the cube's image: it must be drawn.
        if (std::abs(uvz->x() - float(ex)) < 0.2f && std::abs(uvz->y() - float(ey)) < 0.2f) CHECK(std::isfinite(t.depth_at(ex, ey)));
        CHECK(covered <= 4);
    }
}

TEST_CASE("render: back faces are culled unless the material is two-sided")
{
    Camera cam = Camera::from_hfov(32, 32, 60.f);
    cam.look_at({0.f, 0.f, 0.5f}, {5.f, 0.f, 0.5f});
    Mesh box = make_box({1.f, 1.f, 1.f}).translate({5.f, 0.f, 0.f});
    Mesh inside_out = box;
    for (auto& tri : inside_out.triangles) std::swap(tri[1], tri[2]);
    RenderTarget t;
    auto covered = [&](const Scene& s) {
        draw(s, cam, t);
        int n = 0;
        for (float z : t.depth) n += std::isfinite(z);
        return n;
    };
    Scene front, back, both;
    front.add(box, Material::solid({1.f, 0.f, 0.f}));
    back.add(inside_out, Material::solid({1.f, 0.f, 0.f}));
    Material two = Material::solid({1.f, 0.f, 0.f});
    two.two_sided = true;
    both.add(inside_out, two);
    const int n = covered(front);
    CHECK(n > 20);
    // Inside out, the box's far faces turn towards the camera: drawn, but at the far face's depth.
    draw(back, cam, t);
    CHECK(t.depth_at(16, 16) == doctest::Approx(5.5f).epsilon(1e-3));
    draw(front, cam, t);
    CHECK(t.depth_at(16, 16) == doctest::Approx(4.5f).epsilon(1e-3));
    draw(both, cam, t);
    CHECK(t.depth_at(16, 16) == doctest::Approx(4.5f).epsilon(1e-3));
}

TEST_CASE("render: a subdivided plane leaves no holes and clipping keeps what is in front")
{
    Scene s;
    s.add(make_plane(40.f, 40.f, 23), Material::noise({0.9f, 0.9f, 0.9f}, {0.1f, 0.1f, 0.1f}, 0.7f));
    Camera cam = Camera::from_hfov(64, 64, 91.f);
    cam.look_at({0.3f, 0.2f, 1.f}, {0.3f, 0.2f, 0.f}, Eigen::Vector3f::UnitX());  // straight down, plane beyond the frustum
    RenderTarget t;
    draw(s, cam, t);
    for (float z : t.depth) CHECK(z == doctest::Approx(1.f).epsilon(1e-4));
    // Looking ahead, the triangles under and behind the camera cross the near plane and are clipped.
    cam.look_at({0.3f, 0.2f, 0.8f}, {3.f, 0.25f, 0.5f});
    draw(s, cam, t);
    int holes = 0;
    for (int y = 40; y < 64; ++y)  // below the horizon
        for (int x = 0; x < 64; ++x) holes += !std::isfinite(t.depth_at(x, y));
    CHECK(holes == 0);
}

TEST_CASE("render: the SIMD raster path agrees with the scalar one")
{
    const Analytic a;
    const Scene scene = make_scene(a);
    Camera cam = Camera::from_hfov(64, 64, 91.f);
    cam.look_at({0.f, 0.f, 1.5f}, {10.f, 0.f, 1.2f});
    detail::RasterBuffers simd, scalar;
    detail::rasterize(scene, cam, cam.intrinsics, simd);
    detail::rasterize<xsimd::unavailable>(scene, cam, cam.intrinsics, scalar);
    int differ = 0;
    for (std::size_t i = 0; i < 64 * 64; ++i) {
        if (simd.triangle[i] != scalar.triangle[i]) {
            ++differ;  // an edge pixel may fall either way when FMA rounds differently
            continue;
        }
        CHECK(simd.inv_depth[i] == doctest::Approx(scalar.inv_depth[i]).epsilon(1e-5));
    }
    CHECK(differ <= 8);
}

TEST_CASE("render: supersampling blends edges and keeps interior depth")
{
    Scene s;
    s.add(make_plane(20.f, 20.f), Material::checker({1.f, 1.f, 1.f}, {0.f, 0.f, 0.f}, 1.f));
    Camera cam = Camera::from_hfov(32, 32, 60.f);
    cam.look_at({0.25f, 0.1f, 3.f}, {0.25f, 0.1f, 0.f}, Eigen::Vector3f::UnitX());
    RenderTarget plain, ss;
    draw(s, cam, plain);
    draw(s, cam, ss, {.supersample = true});
    int grey = 0, grey_plain = 0;
    for (std::size_t i = 0; i < ss.depth.size(); ++i) {
        CHECK(ss.depth[i] == doctest::Approx(plain.depth[i]).epsilon(0.01));
        // Lit colours of the two squares differ; supersampled edge pixels lie strictly between.
        const int g = ss.rgb[3 * i], gp = plain.rgb[3 * i];
        grey += g > 5 && g < 200 && std::abs(g - int(ss.rgb[3 * 16 * 32 + 3 * 16])) > 5;
        grey_plain += gp > 5 && gp < 200 && std::abs(gp - int(plain.rgb[3 * 16 * 32 + 3 * 16])) > 5;
    }
    CHECK(grey > grey_plain);
}

TEST_CASE("render: the same scene and camera give byte-identical frames (also through the deprecated render::render); a reused target allocates nothing")
{
    const Analytic a;
    const Scene scene = make_scene(a);
    Camera cam = Camera::from_hfov(48, 48, 91.f);
    cam.look_at({0.f, 0.f, 1.5f}, {10.f, 0.f, 1.2f});
    RenderTarget t1, t2, t3;
    draw(scene, cam, t1);
    const auto* rgb = t1.rgb.data();
    const auto* z = t1.raster.inv_depth.data();
    draw(scene, cam, t1);
    CHECK(t1.rgb.data() == rgb);
    CHECK(t1.raster.inv_depth.data() == z);
    draw(scene, cam, t2);
    CHECK(t1.rgb == t2.rgb);
    CHECK(std::memcmp(t1.depth.data(), t2.depth.data(), t1.depth.size() * sizeof(float)) == 0);
#if defined(__GNUC__) || defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"  // render::render, kept for one release, is draw
#endif
    render(scene, cam, t3);
#if defined(__GNUC__) || defined(__clang__)
#pragma GCC diagnostic pop
#endif
    CHECK(t1.rgb == t3.rgb);
    CHECK(std::memcmp(t1.depth.data(), t3.depth.data(), t1.depth.size() * sizeof(float)) == 0);
}

TEST_CASE("render: occlusion culling skips hidden objects and nothing else")
{
    Camera cam = Camera::from_hfov(64, 64, 91.f);
    cam.look_at({0.f, 0.f, 1.f}, {10.f, 0.f, 1.f});
    auto frame = [&](bool with_far, float far_y) {
        Scene s;
        s.add(make_box({0.5f, 3.f, 2.f}).translate({4.f, 0.f, 0.f}), Material::solid({0.9f, 0.9f, 0.9f}));
        if (with_far) s.add(make_box({0.5f, 0.5f, 1.f}).translate({9.f, far_y, 0.5f}), Material::solid({0.9f, 0.1f, 0.1f}));
        RenderTarget t;
        draw(s, cam, t);
        return t;
    };
    const RenderTarget without = frame(false, 0.f), hidden = frame(true, 0.f), peeking = frame(true, 4.5f);
    CHECK(hidden.rgb == without.rgb);
    int red = 0;
    for (std::size_t i = 0; i < peeking.depth.size(); ++i) red += peeking.depth[i] > 8.5f && peeking.depth[i] < 9.5f;
    CHECK(red > 4);  // the far box sticks out beside the near one and is drawn
}

TEST_CASE("render: span shading (SIMD noise, per-triangle constants) matches shade_sample per pixel")
{
    // Every texture kind, smooth and flat normals, a two-sided plane, sky, and noise near and far.
    Scene s;
    s.add(make_plane(60.f, 60.f, 3), Material::noise({0.9f, 0.8f, 0.7f}, {0.2f, 0.25f, 0.3f}, 1.5f, 3, 5));
    s.add(make_sphere(1.f, 24, 48).translate({6.f, 1.5f, 1.5f}), Material::noise({0.3f, 0.8f, 0.3f}, {0.1f, 0.3f, 0.1f}, 0.4f, 2, 9));
    s.add(make_cylinder(0.5f, 3.f, 32).translate({5.f, -1.6f, 0.f}), Material::checker({0.8f, 0.1f, 0.1f}, {0.3f, 0.f, 0.f}, 0.3f));
    Material two = Material::noise({1.f, 1.f, 1.f}, {0.f, 0.f, 0.f}, 0.7f, 2, 3);
    two.two_sided = true;
    Eigen::Affine3f up = Eigen::Affine3f::Identity();
    up.translate(Eigen::Vector3f(9.f, 3.f, 1.5f));
    up.rotate(Eigen::AngleAxisf(1.2f, Eigen::Vector3f::UnitY()));
    s.add(make_plane(2.f, 2.f).transform(up), two);
    s.add(make_box({0.6f, 0.6f, 0.6f}).translate({4.f, 0.5f, 0.f}), Material::solid({0.5f, 0.5f, 0.9f}));
    for (int trial = 0; trial < 2; ++trial) {
        Camera cam = Camera::from_hfov(trial ? 61 : 96, trial ? 37 : 64, 91.f);  // odd sizes: partial spans
        cam.look_at({0.f, 0.f, 1.5f}, {10.f, 0.f, 1.2f + float(trial)});
        RenderTarget t, scalar;
        draw(s, cam, t);
        detail::render_frame<xsimd::unavailable>(s, cam, scalar, {});
        const auto& k = cam.intrinsics;
        int off = 0, sky = 0;
        for (int y = 0; y < k.height; ++y)
            for (int x = 0; x < k.width; ++x) {
                const std::size_t i = std::size_t(y * k.width + x);
                const Eigen::Vector3f ray = cam.rotation * Eigen::Vector3f((float(x) - k.cx) / k.fx, (float(y) - k.cy) / k.fy, 1.f);
                const std::uint32_t id = t.raster.triangle[i];
                Eigen::Vector3f ref;
                if (id == Scene::no_triangle) {
                    ++sky;
                    ref = detail::sky_colour(s.lighting, ray);
                    CHECK(t.depth[i] == inf);
                } else {
                    const float z = 1.f / t.raster.inv_depth[i];
                    CHECK(t.depth[i] == z);
                    ref = detail::shade_sample(s, id, cam.position + z * ray, ray, z / k.fx);
                }
                int worst = 0;
                for (int c = 0; c < 3; ++c) {
                    worst = std::max(worst, std::abs(int(t.rgb[3 * i + c]) - int(detail::to_byte(ref[c]))));
                    worst = std::max(worst, std::abs(int(t.rgb[3 * i + c]) - int(scalar.rgb[3 * i + c])));
                }
                off += worst > 1;  // rounding only, except where an octave's cut-off falls on the sample
            }
        INFO("trial " << trial << ": " << off << " pixels off by more than one level");
        CHECK(sky > 0);
        CHECK(off <= k.width * k.height / 500);
    }
}
