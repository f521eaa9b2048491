#include "parallax/vision/resize.hpp"

#include <doctest/doctest.h>

using namespace parallax::vision;

TEST_CASE("resize_bilinear: align_corners=False, as torch.nn.functional.interpolate")
{
    // torch: F.interpolate(tensor([[[[0., 1.]]]]), size=(1, 4), mode='bilinear') = [0, 0.25, 0.75, 1]
    Image<float> a(2, 1, 1);
    a(0, 1) = 1.f;
    const auto b = resize_bilinear(a.view(), 4, 1);
    CHECK(b(0, 0) == 0.f);
    CHECK(b(0, 1) == doctest::Approx(0.25));
    CHECK(b(0, 2) == doctest::Approx(0.75));
    CHECK(b(0, 3) == 1.f);
    // Down by 2: each output centre falls between two inputs -> their mean. [0,1,2,3] -> [0.5, 2.5]
    Image<float> c(4, 1, 1);
    for (std::size_t x = 0; x < 4; ++x) c(0, x) = float(x);
    const auto e = resize_bilinear(c.view(), 2, 1);
    CHECK(e(0, 0) == doctest::Approx(0.5));
    CHECK(e(0, 1) == doctest::Approx(2.5));
}

TEST_CASE("resize_nearest: scikit-image order 0")
{
    Image<float> c(4, 1, 1);
    for (std::size_t x = 0; x < 4; ++x) c(0, x) = float(x);
    const auto e = resize_nearest(c.view(), 2, 1);  // samples floor(0.5 * 2) = 1 and floor(1.5 * 2) = 3
    CHECK(e(0, 0) == 1.f);
    CHECK(e(0, 1) == 3.f);
    const auto u = resize_nearest(c.view(), 8, 1);  // floor((i + 0.5) / 2)
    CHECK(u(0, 0) == 0.f);
    CHECK(u(0, 1) == 0.f);
    CHECK(u(0, 2) == 1.f);
    CHECK(u(0, 7) == 3.f);
}
