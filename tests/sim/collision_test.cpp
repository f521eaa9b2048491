#include "parallax/sim/collision.hpp"

#include <doctest/doctest.h>

#include <limits>

using namespace parallax;
using namespace parallax::sim;
using Kind = render::Obstacle::Kind;

TEST_CASE("collision: distance to each obstacle solid, by hand")
{
    const render::Obstacle cyl{Kind::cylinder, {5.f, 0.f, 0.f}, 0.5f, 6.f};
    CHECK(distance_squared(cyl, {3.0, 0.0, 3.0}) == doctest::Approx(1.5 * 1.5));   // beside it
    CHECK(distance_squared(cyl, {5.0, 0.2, 3.0}) == 0.0);                          // inside
    CHECK(distance_squared(cyl, {5.0, 0.0, 7.0}) == doctest::Approx(1.0));         // above the top cap
    CHECK(distance_squared(cyl, {8.0, 4.0, 8.0}) == doctest::Approx(4.5 * 4.5 + 4.0));  // off the rim: radial 4.5, up 2
    const render::Obstacle ball{Kind::sphere, {0.f, 0.f, 3.f}, 1.f, 2.f};
    CHECK(distance_squared(ball, {0.0, 3.0, 3.0}) == doctest::Approx(4.0));
    CHECK(distance_squared(ball, {0.0, 0.5, 3.0}) == 0.0);
    const render::Obstacle box{Kind::box, {0.f, 0.f, 1.f}, 1.f, 2.f};  // x, y in [-1, 1], z in [1, 3]
    CHECK(distance_squared(box, {2.0, 0.0, 2.0}) == doctest::Approx(1.0));
    CHECK(distance_squared(box, {2.0, 3.0, 0.0}) == doctest::Approx(1.0 + 4.0 + 1.0));
    CHECK(distance_squared(box, {0.5, -0.5, 2.5}) == 0.0);
}

TEST_CASE("collision: contact with obstacles, walls, floor, ceiling and open bounds")
{
    const render::Bounds room{-6.f, 40.f, -12.f, 12.f, 0.f, 9.f, true};
    const std::vector<render::Obstacle> obs{{Kind::cylinder, {5.f, 0.f, 0.f}, 0.5f, 6.f}};
    const double r = 0.25;
    CHECK(contact(obs, room, {4.30, 0.0, 3.0}, r) == Contact::obstacle);
    CHECK(contact(obs, room, {4.20, 0.0, 3.0}, r) == Contact::none);
    CHECK(contact(obs, room, {5.0, 0.0, 6.2}, r) == Contact::obstacle);   // just over the top
    CHECK(contact(obs, room, {5.0, 0.0, 6.3}, r) == Contact::none);
    CHECK(contact(obs, room, {0.0, 11.80, 3.0}, r) == Contact::wall);
    CHECK(contact(obs, room, {0.0, 11.70, 3.0}, r) == Contact::none);
    CHECK(contact(obs, room, {39.8, 0.0, 3.0}, r) == Contact::wall);
    CHECK(contact(obs, room, {0.0, 0.0, 0.2}, r) == Contact::floor);
    CHECK(contact(obs, room, {0.0, 0.0, 8.8}, r) == Contact::ceiling);
    const render::Bounds open{-6.f, 40.f, -10.f, 10.f, 0.f, std::numeric_limits<float>::infinity(), false};
    CHECK(contact({}, open, {0.0, 9.9, 3.0}, r) == Contact::none);  // the corridor is left by the centre
    CHECK(contact({}, open, {0.0, -10.1, 3.0}, r) == Contact::out_of_bounds);
    CHECK(contact({}, open, {0.0, 0.0, 500.0}, r) == Contact::none);
    CHECK(to_string(Contact::out_of_bounds) == "out_of_bounds");
}
