#include "parallax/sim/body_rate_controller.hpp"

#include <doctest/doctest.h>

using namespace parallax::sim;

TEST_CASE("BodyRateController: the torque law J K (w_cmd - w) + w x J w")
{
    Multirotor quad;
    BodyRateController ctl;
    MultirotorState s = quad.hover_state({0, 0, 5});
    s.body_rates = {0.2, -0.1, 0.3};
    const RateCommand cmd{12.0, {0.5, 0.4, -0.2}};
    const Eigen::Vector4d f = ctl.motor_thrusts(quad, s, cmd);
    const Eigen::Vector4d w = quad.allocation() * f;
    const Eigen::Vector3d J = quad.inertia(), r = s.body_rates;
    const double K[3] = {16.6, 16.6, 5.0};
    const Eigen::Vector3d Jw(J[0] * r[0], J[1] * r[1], J[2] * r[2]);
    const Eigen::Vector3d gyro = r.cross(Jw);
    CHECK(w[0] == doctest::Approx(0.73 * 12.0).epsilon(1e-12));
    for (int k = 0; k < 3; ++k)
        CHECK(w[1 + k] == doctest::Approx(J[k] * K[k] * (cmd.body_rates[k] - r[k]) + gyro[k]).epsilon(1e-10));
}

TEST_CASE("BodyRateController: commands are clipped to the rate limit and the thrust range")
{
    Multirotor quad;
    BodyRateController ctl;
    const MultirotorState s = quad.hover_state({0, 0, 5});
    const Eigen::Vector4d over = quad.allocation() * ctl.motor_thrusts(quad, s, {9.81, {50.0, 0.0, 0.0}});
    const Eigen::Vector4d at = quad.allocation() * ctl.motor_thrusts(quad, s, {9.81, {6.0, 0.0, 0.0}});
    CHECK(over[1] == doctest::Approx(at[1]));
    CHECK(ctl.motor_thrusts(quad, s, {-3.0, Eigen::Vector3d::Zero()}).maxCoeff() == 0.0);
}

TEST_CASE("BodyRateController: a roll-rate command is tracked through the motor lag")
{
    Multirotor quad;
    BodyRateController ctl;
    MultirotorState s = quad.hover_state({0, 0, 20});
    for (int i = 0; i < 200; ++i) quad.substep(s, ctl.motor_thrusts(quad, s, {9.81, {1.0, 0.0, -0.5}}), 2.5e-3);
    CHECK(s.body_rates.x() == doctest::Approx(1.0).epsilon(0.01));
    CHECK(s.body_rates.z() == doctest::Approx(-0.5).epsilon(0.02));
    CHECK(std::abs(s.body_rates.y()) < 0.01);
}
