// Intrinsics from the field of view (SPEC Decision 12), look_at, project / unproject.
#include "parallax/render/camera.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax::render;

TEST_CASE("Intrinsics: f = (W/2) / tan(hfov/2), integer pixel centres")
{
    const auto k = Intrinsics::from_hfov(64, 64, 91.f);
    CHECK(k.fx == doctest::Approx(31.446).epsilon(1e-4));  // SPEC §4.2: 31.45 px at 64 px
    CHECK(k.fy == k.fx);
    CHECK(k.cx == 31.5f);
    CHECK(k.cy == 31.5f);
    CHECK(Intrinsics::from_hfov(640, 480, 91.f).fx == doctest::Approx(314.463).epsilon(1e-5));  // AvoidBench's K
    CHECK(k.hfov_degrees() == doctest::Approx(91.f));
    CHECK_THROWS_AS(Intrinsics::from_hfov(64, 64, 180.f), parallax::Error);
    CHECK_THROWS_AS(Intrinsics::from_hfov(0, 64, 90.f), parallax::Error);
}

TEST_CASE("Camera: look_at builds an optical frame (x right, y down, z forward)")
{
    Camera c = Camera::from_hfov(64, 48, 90.f);
    c.look_at({1.f, 2.f, 3.f}, {11.f, 2.f, 3.f});  // along world +x with z up
    CHECK((c.rotation.col(0) - Eigen::Vector3f(0.f, -1.f, 0.f)).norm() < 1e-6f);  // right = -y (y is left)
    CHECK((c.rotation.col(1) - Eigen::Vector3f(0.f, 0.f, -1.f)).norm() < 1e-6f);  // down
    CHECK((c.rotation.col(2) - Eigen::Vector3f(1.f, 0.f, 0.f)).norm() < 1e-6f);
    CHECK(std::abs(c.rotation.determinant() - 1.f) < 1e-6f);
    CHECK_THROWS_AS(c.look_at({0.f, 0.f, 0.f}, {0.f, 0.f, 5.f}), parallax::Error);
}

TEST_CASE("Camera: project and unproject are inverse; points behind the near plane do not project")
{
    Camera c = Camera::from_hfov(64, 48, 90.f);
    c.look_at({1.f, 2.f, 3.f}, {4.f, 6.f, 2.f});
    // By hand: a point 5 m straight ahead lands on the principal point at depth 5.
    const Eigen::Vector3f ahead = c.position + 5.f * c.rotation.col(2);
    const auto p0 = c.project(ahead);
    REQUIRE(p0.has_value());
    CHECK(p0->x() == doctest::Approx(31.5f));
    CHECK(p0->y() == doctest::Approx(23.5f));
    CHECK(p0->z() == doctest::Approx(5.f));
    // One metre to the right at 4 m depth: u = cx + f / 4, with f = 32 for 90 degrees at 64 px.
    const auto p1 = c.project(c.position + 4.f * c.rotation.col(2) + c.rotation.col(0));
    REQUIRE(p1.has_value());
    CHECK(p1->x() == doctest::Approx(31.5f + 8.f));
    for (float u : {0.f, 13.5f, 63.f})
        for (float v : {0.f, 40.f}) {
            const Eigen::Vector3f w = c.unproject(u, v, 7.f);
            const auto back = c.project(w);
            REQUIRE(back.has_value());
            CHECK(back->x() == doctest::Approx(u).epsilon(1e-4));
            CHECK(back->y() == doctest::Approx(v).epsilon(1e-4));
            CHECK(back->z() == doctest::Approx(7.f).epsilon(1e-5));
        }
    CHECK(!c.project(c.position - c.rotation.col(2)).has_value());
    CHECK(!c.project(c.position + 0.01f * c.rotation.col(2)).has_value());  // nearer than near = 5 cm
}
