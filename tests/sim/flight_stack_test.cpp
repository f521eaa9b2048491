#include "parallax/sim/flight_stack.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

using namespace parallax::sim;

TEST_CASE("FlightStack: the hover command holds altitude within 2 cm for 10 s")
{
    FlightStack drone;
    MultirotorState s = drone.multirotor().hover_state({0, 0, 3});
    s.velocity = {0.03, 0.0, -0.05};  // a small drift at the start, so the hold has something to do
    drone.reset(s);
    double worst = 0;
    for (int i = 0; i < 100; ++i) {
        drone.fly(s, VelocityCommand{}, 0.1);
        worst = std::max(worst, std::abs(s.position.z() - 3.0));
    }
    CHECK(worst < 0.02);
    CHECK(std::abs(s.position.z() - 3.0) < 0.002);  // the reference pulls it back
    CHECK(std::hypot(s.position.x(), s.position.y()) < 0.02);
    CHECK(s.time == doctest::Approx(10.0));
}

TEST_CASE("FlightStack: a 1 m/s forward step reaches 0.9 m/s within 1.5 s, overshoot under 20%")
{
    FlightStack drone;
    MultirotorState s = drone.multirotor().hover_state({0, 0, 3});
    drone.reset(s);
    double t90 = -1, peak = 0, worst_z = 0;
    for (int i = 0; i < 400; ++i) {
        drone.fly(s, VelocityCommand{{1.0, 0.0, 0.0}, 0.0}, 0.01);
        if (t90 < 0 && s.velocity.x() >= 0.9) t90 = s.time;
        peak = std::max(peak, s.velocity.x());
        worst_z = std::max(worst_z, std::abs(s.position.z() - 3.0));
    }
    INFO("t90 = " << t90 << " s, peak = " << peak << " m/s");
    CHECK(t90 > 0);
    CHECK(t90 <= 1.5);
    CHECK(peak < 1.2);
    CHECK(s.velocity.x() == doctest::Approx(1.0).epsilon(0.05));
    CHECK(std::abs(s.velocity.y()) < 1e-6);
    CHECK(worst_z < 0.05);
}

TEST_CASE("FlightStack: a climb step and a lateral step in a turned heading")
{
    FlightStack drone;
    MultirotorState s = drone.multirotor().hover_state({0, 0, 3}, 1.0);
    drone.reset(s);
    drone.fly(s, VelocityCommand{{0.0, 0.0, 1.0}, 0.0}, 1.5);
    CHECK(s.velocity.z() == doctest::Approx(1.0).epsilon(0.05));
    drone.fly(s, VelocityCommand{{0.0, 1.0, 0.0}, 0.0}, 2.0);
    // Body +y at heading 1 rad is world (-sin 1, cos 1).
    CHECK(s.velocity.x() == doctest::Approx(-std::sin(1.0)).epsilon(0.05));
    CHECK(s.velocity.y() == doctest::Approx(std::cos(1.0)).epsilon(0.05));
    CHECK(std::abs(s.velocity.z()) < 0.05);
}

TEST_CASE("FlightStack: yaw-rate tracking")
{
    FlightStack drone;
    MultirotorState s = drone.multirotor().hover_state({0, 0, 3});
    drone.reset(s);
    drone.fly(s, VelocityCommand{{0, 0, 0}, 0.5}, 1.5);
    CHECK(s.body_rates.z() == doctest::Approx(0.5).epsilon(0.01));
    const double yaw0 = yaw_of(s.attitude);
    drone.fly(s, VelocityCommand{{0, 0, 0}, 0.5}, 2.0);
    CHECK(std::remainder(yaw_of(s.attitude) - yaw0, 2 * std::numbers::pi) == doctest::Approx(1.0).epsilon(0.01));
    // And back the other way while flying forward.
    drone.fly(s, VelocityCommand{{1, 0, 0}, -0.8}, 2.0);
    CHECK(s.body_rates.z() == doctest::Approx(-0.8).epsilon(0.03));
    CHECK(std::abs(s.position.z() - 3.0) < 0.05);
}

TEST_CASE("FlightStack: rate commands bypass the velocity loop")
{
    FlightStack drone;
    MultirotorState s = drone.multirotor().hover_state({0, 0, 3});
    drone.fly(s, RateCommand{9.81, {0.0, 0.0, 1.0}}, 1.0);
    CHECK(s.body_rates.z() == doctest::Approx(1.0).epsilon(0.01));
}

TEST_CASE("FlightStack: the same commands give bit-identical trajectories")
{
    auto run = [] {
        FlightStack drone;
        MultirotorState s = drone.multirotor().hover_state({0, 0, 3});
        drone.reset(s);
        for (int i = 0; i < 50; ++i) drone.fly(s, VelocityCommand{{std::sin(0.3 * i), std::cos(0.2 * i), 0.1}, 0.2}, 0.1);
        return s;
    };
    const MultirotorState a = run(), b = run();
    CHECK(a.position == b.position);
    CHECK(a.attitude.coeffs() == b.attitude.coeffs());
    CHECK(a.motor_speeds == b.motor_speeds);
}
