#include "parallax/rl/box.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax;

TEST_CASE("rl::Box: contains and clip over a static shape")
{
    static constexpr rl::Box<Shape<2>> box{{-1.f, 0.f}, {1.f, 5.f}};
    static_assert(decltype(box)::size == 2 && box.low[0] == -1.f);
    float x[2] = {2.f, -1.f};
    CHECK_FALSE(box.contains(x));
    box.clip(x);
    CHECK(x[0] == 1.f);
    CHECK(x[1] == 0.f);
    CHECK(box.contains(x));
    const float nan[2] = {NAN, 1.f};
    CHECK_FALSE(box.contains(nan));
    static constexpr rl::UniformBox<Shape<3>> unit{0.f, 1.f};
    const float y[3] = {0.f, 0.5f, 1.f};
    CHECK(unit.contains(y));
}
