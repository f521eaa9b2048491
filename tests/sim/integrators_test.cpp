#include "parallax/sim/integrators.hpp"

#include <Eigen/Core>
#include <doctest/doctest.h>

#include <cmath>

using namespace parallax::sim;

namespace {
// x'' = -x from (1, 0): x(t) = cos t, the exact solution the steps are measured against.
template <class Step>
double oscillator_error(double dt, Step step)
{
    Eigen::Vector2d x(1.0, 0.0);
    const int n = static_cast<int>(std::lround(1.0 / dt));
    for (int i = 0; i < n; ++i) x = step(x, dt, [](const Eigen::Vector2d& s) { return Eigen::Vector2d(s[1], -s[0]); });
    return std::hypot(x[0] - std::cos(1.0), x[1] + std::sin(1.0));
}
}  // namespace

TEST_CASE("rk4_step: one step matches the Taylor series to 4th order")
{
    // x' = x: one RK4 step gives exactly 1 + h + h^2/2 + h^3/6 + h^4/24.
    const double h = 0.1;
    const Eigen::Matrix<double, 1, 1> x = rk4_step(Eigen::Matrix<double, 1, 1>(1.0), h,
                                                   [](const Eigen::Matrix<double, 1, 1>& s) { return s; });
    CHECK(x[0] == doctest::Approx(1 + h + h * h / 2 + h * h * h / 6 + h * h * h * h / 24).epsilon(1e-15));
}

TEST_CASE("rk4_step and euler_step converge at orders 4 and 1")
{
    auto rk4 = [](const Eigen::Vector2d& x, double dt, auto f) { return rk4_step(x, dt, f); };
    auto euler = [](const Eigen::Vector2d& x, double dt, auto f) { return euler_step(x, dt, f); };
    const double r1 = oscillator_error(0.02, rk4), r2 = oscillator_error(0.01, rk4);
    CHECK(r2 < 1e-9);
    CHECK(r1 / r2 == doctest::Approx(16.0).epsilon(0.05));
    const double e1 = oscillator_error(0.02, euler), e2 = oscillator_error(0.01, euler);
    CHECK(e1 / e2 == doctest::Approx(2.0).epsilon(0.05));
}
