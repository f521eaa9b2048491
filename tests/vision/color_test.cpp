#include "parallax/vision/color.hpp"

#include <doctest/doctest.h>

using namespace parallax::vision;

TEST_CASE("rgb_to_grey: OpenCV's fixed-point weights")
{
    Image<std::uint8_t> rgb(3, 1, 3, 0);
    rgb(0, 0, 0) = 255;                                        // red: 0.299 * 255 = 76.2 -> 76
    rgb(0, 1, 1) = 255;                                        // green: 0.587 * 255 = 149.7 -> 150
    rgb(0, 2, 0) = 10, rgb(0, 2, 1) = 200, rgb(0, 2, 2) = 30;  // 2.99 + 117.4 + 3.42 = 123.8 -> 124
    const auto g = rgb_to_grey(rgb.view());
    CHECK(int(g(0, 0)) == 76);
    CHECK(int(g(0, 1)) == 150);
    CHECK(int(g(0, 2)) == 124);
}

TEST_CASE("to_u8: truncates as numpy's astype(uint8)")
{
    Image<float> f(4, 1, 1);
    f(0, 0) = 0.999f, f(0, 1) = 0.5f, f(0, 2) = -0.2f, f(0, 3) = 1.5f;
    const auto u = to_u8(f.view());
    CHECK(int(u(0, 0)) == 254);
    CHECK(int(u(0, 1)) == 127);
    CHECK(int(u(0, 2)) == 0);
    CHECK(int(u(0, 3)) == 255);
}
