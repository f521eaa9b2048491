#include "parallax/core/check.hpp"

#include "parallax/layers/linear.hpp"
#include "parallax/nets/sequential.hpp"

#include <doctest/doctest.h>

#include <limits>

using namespace parallax;

TEST_CASE("check_finite names the component and the element")
{
    Tensor<Shape<3>> t(2);
    CHECK_NOTHROW(check_finite(t, "x"));
    t(1, 2) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_WITH_AS(check_finite(t, "parallax::Test"), doctest::Contains("sample 1, element 2"), Error);
}

TEST_CASE("Sequential checks every layer's output when ctx.check_finite is set")
{
    Sequential<Shape<2>, Linear<3>, Linear<1>> net;
    Rng rng(1);
    net.init(rng);
    net.get<0>().weight.value[0] = std::numeric_limits<float>::infinity();
    Tensor<Shape<2>> x(1);
    x.fill(1.f);
    Tensor<Shape<1>> y;
    decltype(net)::Cache c;
    Context ctx;
    CHECK_NOTHROW(net.forward(x, y, c, ctx));   // off by default
    ctx.check_finite = true;
    CHECK_THROWS_WITH_AS(net.forward(x, y, c, ctx), doctest::Contains("parallax::Sequential: layer 0"), Error);
}
