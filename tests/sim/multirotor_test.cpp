#include "parallax/sim/multirotor.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax::sim;

TEST_CASE("Multirotor: Flightmare parameters and the thrust map")
{
    Multirotor quad;
    // SPEC §5.1: J = m/12 l^2 diag(4.5, 4.5, 7), T(3000 rad/s) = 21.71 N.
    CHECK(quad.inertia()[0] == doctest::Approx(0.0079114).epsilon(1e-4));
    CHECK(quad.inertia()[2] == doctest::Approx(0.0123067).epsilon(1e-4));
    CHECK(quad.thrust_max() == doctest::Approx(21.71).epsilon(1e-3));
    for (double t : {0.0, 1.0, 1.79, 10.0, 21.0}) CHECK(quad.thrust_of(quad.speed_for(t)) == doctest::Approx(t).epsilon(1e-12));
    CHECK(quad.hover_thrust() == doctest::Approx(0.73 * 9.81 / 4));
}

TEST_CASE("Multirotor: the allocation is r x f plus kappa times the spin")
{
    Multirotor quad;
    const double h = 0.17 / std::sqrt(2.0);
    // Flightmare's t_BM columns and spins, written out independently of the class.
    const double mx[4] = {h, -h, -h, h}, my[4] = {-h, -h, h, h}, spin[4] = {1, -1, 1, -1};
    const Eigen::Vector4d f(1.0, 2.0, 3.5, 0.25);
    Eigen::Vector3d tau = Eigen::Vector3d::Zero();
    for (int i = 0; i < 4; ++i)
        tau += Eigen::Vector3d(mx[i], my[i], 0).cross(Eigen::Vector3d(0, 0, f[i])) + Eigen::Vector3d(0, 0, 0.016 * spin[i] * f[i]);
    const Eigen::Vector4d w = quad.allocation() * f;
    CHECK(w[0] == doctest::Approx(f.sum()));
    for (int k = 0; k < 3; ++k) CHECK(w[1 + k] == doctest::Approx(tau[k]).epsilon(1e-12));
    // allocate() inverts it inside the motor range.
    const Eigen::Vector4d back = quad.allocate(w[0], w.tail<3>());
    for (int i = 0; i < 4; ++i) CHECK(back[i] == doctest::Approx(f[i]).epsilon(1e-12));
    CHECK(quad.allocate(-5.0, Eigen::Vector3d::Zero()).maxCoeff() == 0.0);
    CHECK(quad.allocate(500.0, Eigen::Vector3d::Zero()).minCoeff() == doctest::Approx(quad.thrust_max()));
}

TEST_CASE("Multirotor: free fall matches g")
{
    Multirotor quad;
    MultirotorState s;
    s.position = {0, 0, 50};
    s.velocity = {1.0, -0.5, 0.0};
    // Motors stopped and asked for nothing: the thrust map is negative at the lowest speed, clipped to 0.
    for (int i = 0; i < 400; ++i) quad.substep(s, Eigen::Vector4d::Zero(), 2.5e-3);
    CHECK(s.time == doctest::Approx(1.0));
    CHECK(s.position.z() == doctest::Approx(50.0 - 0.5 * 9.81).epsilon(1e-12));
    CHECK(s.velocity.z() == doctest::Approx(-9.81).epsilon(1e-12));
    CHECK(s.position.x() == doctest::Approx(1.0).epsilon(1e-12));
    CHECK(s.position.y() == doctest::Approx(-0.5).epsilon(1e-12));
}

TEST_CASE("Multirotor: hover thrust holds a hover state still")
{
    Multirotor quad;
    MultirotorState s = quad.hover_state({1, 2, 3}, 0.7);
    quad.step(s, Eigen::Vector4d::Constant(quad.hover_thrust()), 10.0);
    CHECK((s.position - Eigen::Vector3d(1, 2, 3)).norm() < 1e-9);
    CHECK(yaw_of(s.attitude) == doctest::Approx(0.7).epsilon(1e-12));
}

TEST_CASE("Multirotor: motors lag with the time constant")
{
    Multirotor quad;
    MultirotorState s = quad.hover_state({0, 0, 10});
    const double w0 = s.motor_speeds[0], w1 = quad.speed_for(3.0);
    quad.step(s, Eigen::Vector4d::Constant(3.0), 0.033);
    // First order: w(t) = w1 + (w0 - w1) exp(-t / tau), here exactly one time constant.
    CHECK(s.motor_speeds[2] == doctest::Approx(w1 + (w0 - w1) * std::exp(-1.0)).epsilon(1e-9));
}

TEST_CASE("Multirotor: a held tilt accelerates along the body z axis")
{
    Multirotor quad;
    MultirotorState s = quad.hover_state({0, 0, 10});
    const double roll = 0.3;
    s.attitude = Eigen::Quaterniond(Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
    const double f = 2.5;  // per motor, equal: no torque
    s.motor_speeds.setConstant(quad.speed_for(f));
    quad.step(s, Eigen::Vector4d::Constant(f), 1.0);
    const double a = 4 * f / 0.73;
    // Rotating +roll about x turns body z to (0, -sin, cos).
    CHECK(s.velocity.y() == doctest::Approx(-a * std::sin(roll)).epsilon(1e-9));
    CHECK(s.velocity.z() == doctest::Approx(a * std::cos(roll) - 9.81).epsilon(1e-9));
    CHECK(s.position.y() == doctest::Approx(-0.5 * a * std::sin(roll)).epsilon(1e-9));
}

TEST_CASE("Multirotor: torque-free tumbling conserves angular momentum and energy; |q| stays 1")
{
    Multirotor quad;
    MultirotorState s = quad.hover_state({0, 0, 100});
    s.body_rates = {2.0, -1.0, 3.0};
    const Eigen::Vector3d J = quad.inertia();
    auto momentum = [&] { return Eigen::Vector3d(s.attitude * J.cwiseProduct(s.body_rates)); };
    auto energy = [&] { return 0.5 * s.body_rates.dot(J.cwiseProduct(s.body_rates)); };
    const Eigen::Vector3d L0 = momentum();
    const double E0 = energy();
    double worst_norm = 0;
    for (int i = 0; i < 2000; ++i) {
        quad.substep(s, Eigen::Vector4d::Constant(quad.hover_thrust()), 2.5e-3);  // equal thrusts: no torque
        worst_norm = std::max(worst_norm, std::abs(s.attitude.norm() - 1.0));
    }
    CHECK((momentum() - L0).norm() < 1e-8 * L0.norm());
    CHECK(energy() == doctest::Approx(E0).epsilon(1e-8));
    CHECK(worst_norm < 1e-14);
}

TEST_CASE("Multirotor: a constant yaw torque spins up as tau / Jz")
{
    Multirotor quad;
    MultirotorState s = quad.hover_state({0, 0, 10});
    for (int i = 0; i < 100; ++i) quad.integrate(s, 9.81, Eigen::Vector3d(0, 0, 0.01), 2.5e-3);
    const double alpha = 0.01 / quad.inertia()[2];
    CHECK(s.body_rates.z() == doctest::Approx(alpha * 0.25).epsilon(1e-12));
    CHECK(yaw_of(s.attitude) == doctest::Approx(0.5 * alpha * 0.25 * 0.25).epsilon(1e-10));
    CHECK(s.position.z() == doctest::Approx(10.0).epsilon(1e-12));
}

TEST_CASE("Multirotor: bad parameters are refused")
{
    MultirotorParams p;
    p.mass = 0;
    CHECK_THROWS_AS(Multirotor{p}, parallax::Error);
    p = {};
    p.motor_speed_max = 100;
    CHECK_THROWS_AS(Multirotor{p}, parallax::Error);
}
