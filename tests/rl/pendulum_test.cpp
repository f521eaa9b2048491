#include "parallax/rl/pendulum.hpp"

#include "parallax/rl/concepts.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax;

TEST_CASE("Pendulum: spaces and the Environment concept")
{
    static_assert(rl::Environment<rl::Pendulum>);
    static_assert(decltype(rl::Pendulum::observation_space)::size == 3);
    CHECK(rl::Pendulum::action_space.low[0] == -2.f);
    CHECK(rl::Pendulum::action_space.high[0] == 2.f);
    CHECK(rl::Pendulum::observation_space.high[2] == 8.f);
}

TEST_CASE("Pendulum: steps follow Gymnasium's dynamics and reward, computed by hand")
{
    rl::Pendulum env;
    const auto obs = env.reset(5);
    double th = env.theta(), thd = env.theta_dot();
    CHECK(th >= -M_PI);
    CHECK(th <= M_PI);
    CHECK(std::abs(thd) <= 1.0);
    CHECK(obs[0] == doctest::Approx(std::cos(th)));
    CHECK(obs[1] == doctest::Approx(std::sin(th)));
    CHECK(obs[2] == doctest::Approx(thd));
    // Gymnasium pendulum.py: u clipped to 2; cost uses the state before the step.
    const float actions[3] = {1.5f, 5.f, -0.25f};
    for (float a : actions) {
        const double u = std::fmin(std::fmax(double(a), -2.0), 2.0);
        double ang = std::fmod(th + M_PI, 2 * M_PI);
        if (ang < 0) ang += 2 * M_PI;
        ang -= M_PI;
        const double cost = ang * ang + 0.1 * thd * thd + 0.001 * u * u;
        double new_thd = thd + (3 * 10.0 / 2 * std::sin(th) + 3.0 * u) * 0.05;
        new_thd = std::fmin(std::fmax(new_thd, -8.0), 8.0);
        const double new_th = th + new_thd * 0.05;
        const auto r = env.step({a});
        CHECK(r.reward == doctest::Approx(-cost).epsilon(1e-6));
        CHECK(env.theta_dot() == doctest::Approx(new_thd).epsilon(1e-12));
        CHECK(env.theta() == doctest::Approx(new_th).epsilon(1e-12));
        CHECK(r.observation[0] == doctest::Approx(std::cos(new_th)));
        CHECK(r.observation[2] == doctest::Approx(new_thd));
        CHECK_FALSE(r.terminated);
        th = new_th;
        thd = new_thd;
    }
}

TEST_CASE("Pendulum: the same seed gives the same start; truncation after 200 steps")
{
    rl::Pendulum a, b;
    a.reset(9);
    b.reset(9);
    CHECK(a.theta() == b.theta());
    b.reset(10);
    CHECK(a.theta() != b.theta());
    std::size_t steps = 0;
    for (;;) {
        const auto r = a.step({0.f});
        ++steps;
        CHECK_FALSE(r.terminated);
        if (r.truncated) break;
        REQUIRE(steps < 1000);
    }
    CHECK(steps == 200);
}
