// parallax/sim/integrators.hpp: fixed-step explicit integrators for x' = f(x) over fixed-size vectors.
//
// `rk4_step` is the classic 4th-order Runge-Kutta step (Flightmare's IntegratorRK4), `euler_step`
// the 1st-order one used to cross-check it. X is any value type with X + double * X (an Eigen
// fixed-size vector), f maps X to X; nothing is allocated, so the compiler keeps X in registers.
//   Eigen::Vector2d x{1, 0};
//   x = parallax::sim::rk4_step(x, 0.01, [](const Eigen::Vector2d& s) { return Eigen::Vector2d(s[1], -s[0]); });
#pragma once

#include <concepts>

namespace parallax::sim {

template <class F, class X>
concept Derivative = requires(F f, const X& x) {
    { f(x) } -> std::convertible_to<X>;
};

template <class X, Derivative<X> F>
constexpr X rk4_step(const X& x, double dt, F&& f)
{
    const X k1 = f(x);
    const X k2 = f(X(x + (0.5 * dt) * k1));
    const X k3 = f(X(x + (0.5 * dt) * k2));
    const X k4 = f(X(x + dt * k3));
    return X(x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4));
}

template <class X, Derivative<X> F>
constexpr X euler_step(const X& x, double dt, F&& f)
{
    return X(x + dt * f(x));
}

}  // namespace parallax::sim
