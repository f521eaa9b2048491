// Shared by the layer tests: a save/load round trip through io/serialize.hpp must reproduce the outputs bit for bit.
#pragma once

#include "parallax/io/serialize.hpp"

#include <doctest/doctest.h>

#include <sstream>

template <class L, class In, class Fwd>
void check_round_trip(L& a, const In& x, Fwd&& forward)
{
    L b;
    std::stringstream s;
    parallax::io::save_state(a, s);
    parallax::io::load_state(b, s, "memory");
    auto ya = forward(a, x);
    auto yb = forward(b, x);
    REQUIRE(ya.size() == yb.size());
    for (std::size_t i = 0; i < ya.size(); ++i) CHECK(ya[i] == yb[i]);
}
