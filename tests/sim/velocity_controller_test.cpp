#include "parallax/sim/velocity_controller.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <numbers>

using namespace parallax::sim;

TEST_CASE("VelocityController: hovering asks for g and no rates")
{
    Multirotor quad;
    VelocityController vc;
    const MultirotorState s = quad.hover_state({0, 0, 3}, 0.4);
    vc.reset(s);
    const RateCommand r = vc.update(quad, s, {}, 2.5e-3);
    CHECK(r.collective_thrust == doctest::Approx(9.81).epsilon(1e-12));
    CHECK(r.body_rates.norm() < 1e-12);
}

TEST_CASE("VelocityController: the command is in the heading frame and tilts the right way")
{
    Multirotor quad;
    VelocityController vc;
    // Heading 0: forward needs thrust tilted to +x, a positive pitch rate (rotation about body y).
    MultirotorState s = quad.hover_state({0, 0, 3});
    vc.reset(s);
    RateCommand r = vc.update(quad, s, {{1, 0, 0}, 0.0}, 2.5e-3);
    CHECK(r.body_rates.y() > 0.1);
    CHECK(std::abs(r.body_rates.x()) < 1e-9);
    // Left (+y) needs body z toward +y: a negative roll rate.
    vc.reset(s);
    r = vc.update(quad, s, {{0, 1, 0}, 0.0}, 2.5e-3);
    CHECK(r.body_rates.x() < -0.1);
    // Heading +90 deg: "forward" is world +y, which in the body frame is again a pitch.
    s = quad.hover_state({0, 0, 3}, std::numbers::pi / 2);
    vc.reset(s);
    r = vc.update(quad, s, {{1, 0, 0}, 0.0}, 2.5e-3);
    CHECK(r.body_rates.y() > 0.1);
    CHECK(std::abs(r.body_rates.x()) < 1e-9);
    // Up asks for more thrust, no tilt.
    vc.reset(s);
    r = vc.update(quad, s, {{0, 0, 1}, 0.0}, 2.5e-3);
    CHECK(r.collective_thrust == doctest::Approx(9.81 + 4.0 * 1.0 + 2.0 * 2.5e-3).epsilon(1e-9));
    // A yaw-rate command is fed forward.
    vc.reset(s);
    r = vc.update(quad, s, {{0, 0, 0}, 0.7}, 2.5e-3);
    CHECK(r.body_rates.z() == doctest::Approx(0.7).epsilon(1e-9));
}

TEST_CASE("VelocityController: the reference does not wind up behind a blocked drone")
{
    Multirotor quad;
    VelocityController vc;
    const MultirotorState s = quad.hover_state({0, 0, 3});
    vc.reset(s);
    for (int i = 0; i < 4000; ++i) vc.update(quad, s, {{3, 0, 0}, 1.0}, 2.5e-3);
    CHECK((vc.position_reference() - s.position).norm() == doctest::Approx(0.5));
    CHECK(std::abs(vc.yaw_reference()) == doctest::Approx(0.5));
}
