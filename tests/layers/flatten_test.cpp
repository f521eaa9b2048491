#include "parallax/layers/flatten.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"
#include "parallax/layers/conv2d.hpp"
#include "parallax/layers/linear.hpp"
#include "parallax/layers/max_pool2d.hpp"
#include "parallax/layers/upsample.hpp"
#include "parallax/nets/sequential.hpp"

#include <doctest/doctest.h>

#include <sstream>
#include <string>
#include <vector>

using namespace parallax;

using Flat = FlattenLayer<Shape<3, 4, 2>, double>;

TEST_CASE("Flatten: shapes")
{
    static_assert(Layer<Flat>);
    static_assert(LayerConfig<Flatten, Shape<8, 8, 16>>);
    static_assert(std::is_same_v<Flat::out_shape, Shape<24>>);
    static_assert(std::is_same_v<Flatten::bind<Shape<7>>::out_shape, Shape<7>>);
    using Net = SequentialLayer<Shape<4, 4, 3>, double, Flatten, Linear<5>>;
    static_assert(std::is_same_v<Net::out_shape, Shape<5>>);
    Flat f;
    CHECK(parameter_count(f) == 0);
}

TEST_CASE("Flatten: forward matches a naive loop (h, w, c order)")
{
    Rng rng(1);
    Tensor<Shape<3, 4, 2>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    Tensor<Shape<24>, double> y;
    Flat f;
    Flat::Cache c;
    Context ctx;
    f.forward(x, y, c, ctx);
    REQUIRE(y.batch() == 2);
    CHECK(y.owns());  // a copy, not a view of x
    for (std::size_t b = 0; b < 2; ++b)
        for (std::size_t h = 0; h < 3; ++h)
            for (std::size_t w = 0; w < 4; ++w)
                for (std::size_t ch = 0; ch < 2; ++ch) CHECK(y(b, (h * 4 + w) * 2 + ch) == x(b, h, w, ch));
}

TEST_CASE("Flatten: gradients match finite differences")
{
    Rng rng(2);
    Tensor<Shape<3, 4, 2>, double> x(3);
    fill_normal(x, rng, 0.0, 1.0);
    Flat f;
    Context ctx;
    const auto rep = grad_check(f, x, ctx, 1e-6, 400);
    INFO(rep.worst);
    CHECK(rep.checked == x.size());
    CHECK(rep.max_error < 1e-8);
}

TEST_CASE("Flatten: save/load round trip")
{
    Flat a, b;
    std::stringstream s;
    io::save_state(a, s);
    CHECK(io::collect_state(a).empty());
    io::load_state(b, s, "memory");
    CHECK(s.peek() == std::char_traits<char>::eof());
}

TEST_CASE("Flatten: ends a Sequential of the conv family; the whole chain passes the gradient check")
{
    using Net = SequentialLayer<Shape<6, 6, 2>, double, Conv2d<3, 3, 1, 1>, MaxPool2d<2>, Upsample2x, Conv2d<2, 1>, Flatten,
                                Linear<4>>;
    static_assert(Layer<Net>);
    static_assert(std::is_same_v<Net::out_shape, Shape<4>>);
    Net net;
    Rng rng(3);
    net.init(rng);
    std::vector<std::string> names;
    net.visit_parameters([&](std::string_view name, auto&) { names.emplace_back(name); });
    CHECK(names == std::vector<std::string>{"0.weight", "0.bias", "3.weight", "3.bias", "5.weight", "5.bias"});
    Tensor<Shape<6, 6, 2>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    Context ctx;
    const auto rep = grad_check(net, x, ctx);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-7);
}
