// Rig geometry (SPEC Decision 12) and stereo consistency: the right image warped by the ground-truth
// disparity reproduces the left image away from occlusions.
#include "parallax/render/stereo.hpp"

#include "parallax/core/random.hpp"
#include "parallax/render/rasterizer.hpp"
#include "parallax/render/scenes.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <vector>

using namespace parallax::render;

TEST_CASE("StereoRig: mounts, orientation and disparity")
{
    const auto k = Intrinsics::from_hfov(64, 64, 91.f);
    const auto rig = StereoRig::asymmetric(k);
    const Eigen::Quaternionf yaw(Eigen::AngleAxisf(0.5f * 3.14159265f, Eigen::Vector3f::UnitZ()));  // facing +y
    const Eigen::Vector3f body(1.f, 2.f, 3.f);
    const auto [l, r] = rig.cameras(yaw, body);
    // Left at body (0.2, 0, 0.3): after a 90 degree yaw, body x is world y.
    CHECK((l.position - Eigen::Vector3f(1.f, 2.2f, 3.3f)).norm() < 1e-5f);
    // Right 0.48 m to the right: body -y, which is world +x after the yaw.
    CHECK((r.position - Eigen::Vector3f(1.48f, 2.2f, 3.3f)).norm() < 1e-5f);
    CHECK((l.rotation.col(2) - Eigen::Vector3f::UnitY()).norm() < 1e-5f);   // looking along body x
    CHECK((l.rotation.col(1) + Eigen::Vector3f::UnitZ()).norm() < 1e-5f);   // image down = world down
    CHECK((l.rotation - r.rotation).norm() < 1e-6f);
    const auto sym = StereoRig::symmetric(k, 0.12f);
    CHECK((sym.left_mount - Eigen::Vector3f(0.2f, 0.06f, 0.3f)).norm() < 1e-6f);
    CHECK((sym.right_mount() - Eigen::Vector3f(0.2f, -0.06f, 0.3f)).norm() < 1e-6f);
    CHECK(rig.disparity(10.f) == doctest::Approx(k.fx * 0.48f / 10.f));
    CHECK(rig.disparity(std::numeric_limits<float>::infinity()) == 0.f);
    // A world point seen by both eyes is shifted by exactly the disparity along the rows.
    const Eigen::Vector3f p(1.5f, 9.f, 3.7f);
    const auto pl = l.project(p), pr = r.project(p);
    REQUIRE(pl.has_value());
    REQUIRE(pr.has_value());
    CHECK(pl->x() - pr->x() == doctest::Approx(rig.disparity(pl->z())).epsilon(1e-4));
    CHECK(pl->y() == doctest::Approx(pr->y()).epsilon(1e-5));
}

TEST_CASE("StereoRig: the right view warped by the left view's disparity matches the left view")
{
    parallax::Rng rng(11);
    const World world = make_indoor(IndoorParams::evaluation(), rng);
    const auto rig = StereoRig::asymmetric(Intrinsics::from_hfov(96, 96, 91.f), 0.48f);
    const Eigen::Quaternionf q(Eigen::AngleAxisf(0.2f, Eigen::Vector3f::UnitZ()));
    const auto [lc, rc] = rig.cameras(q, Eigen::Vector3f(-1.8f, 0.5f, 2.7f));
    RenderTarget left, right;
    draw(world.scene, lc, left, {.supersample = true});
    draw(world.scene, rc, right, {.supersample = true});
    std::vector<float> disparity;
    rig.disparity_map(left, disparity);
    const int w = 96, h = 96;
    double err = 0.0;
    int n = 0, bad = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float d = disparity[std::size_t(y * w + x)];
            const float xr = float(x) - d;
            const int x0 = int(std::floor(xr));
            if (x0 < 1 || x0 + 2 >= w) continue;
            // Not occluded: the right view sees the same depth at both neighbours of the match.
            const float zl = left.depth_at(x, y);
            bool visible = std::isfinite(zl);
            for (int xx = x0 - 1; xx <= x0 + 2 && visible; ++xx) visible = std::abs(right.depth_at(xx, y) - zl) < 0.01f * zl + 0.02f;
            if (!visible) continue;
            const float a = xr - float(x0);
            for (int c = 0; c < 3; ++c) {
                const float v = (1.f - a) * right.pixel(x0, y)[c] + a * right.pixel(x0 + 1, y)[c];
                const float e = std::abs(v - float(left.pixel(x, y)[c]));
                err += e;
                bad += e > 24.f;
                ++n;
            }
        }
    INFO("mean abs error " << err / n << " over " << n / 3 << " pixels, " << bad << " channel values off by > 24");
    CHECK(n / 3 > w * h / 2);
    CHECK(err / n < 3.0);
    CHECK(bad < n / 100);
    // And the check has teeth: without the shift the images disagree.
    double err0 = 0.0;
    for (std::size_t i = 0; i < left.rgb.size(); ++i) err0 += std::abs(int(left.rgb[i]) - int(right.rgb[i]));
    CHECK(err0 / double(left.rgb.size()) > 2.0 * err / n);
}
