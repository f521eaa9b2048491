#include "parallax/layers/linear.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"

#include <doctest/doctest.h>

#include <sstream>

using namespace parallax;

using Tokens = LinearLayer<Shape<5, 7>, 3, true, double>;
using NoBias = LinearLayer<Shape<7>, 4, false, double>;

TEST_CASE("Linear: shapes")
{
    static_assert(Layer<Tokens>);
    static_assert(Layer<NoBias>);
    static_assert(LayerConfig<Linear<3>, Shape<5, 7>>);
    static_assert(std::is_same_v<Tokens::out_shape, Shape<5, 3>>);
    static_assert(std::is_same_v<Linear<10>::bind<Shape<2, 3, 8>>::out_shape, Shape<2, 3, 10>>);
    Tokens l;
    CHECK(parameter_count(l) == 3 * 7 + 3);
    NoBias nb;
    CHECK(parameter_count(nb) == 4 * 7);
}

TEST_CASE("Linear: forward matches a naive loop")
{
    Rng rng(1);
    Tokens l;
    l.init(rng);
    Tensor<Shape<5, 7>, double> x(3);
    fill_normal(x, rng, 0.0, 1.0);
    Tensor<Shape<5, 3>, double> y;
    Tokens::Cache c;
    Context ctx;
    l.forward(x, y, c, ctx);
    REQUIRE(y.batch() == 3);
    for (std::size_t b = 0; b < 3; ++b)
        for (std::size_t t = 0; t < 5; ++t)
            for (std::size_t o = 0; o < 3; ++o) {
                double acc = l.bias.value[o];
                for (std::size_t i = 0; i < 7; ++i) acc += l.weight.value(0, o, i) * x(b, t, i);
                CHECK(y(b, t, o) == doctest::Approx(acc).epsilon(1e-12));
            }
}

TEST_CASE("Linear: gradients match finite differences")
{
    Rng rng(2);
    Context ctx;
    {
        Tokens l;
        l.init(rng);
        Tensor<Shape<5, 7>, double> x(2);
        fill_normal(x, rng, 0.0, 1.0);
        auto rep = grad_check(l, x, ctx);
        INFO(rep.worst);
        CHECK(rep.max_error < 1e-7);
    }
    {
        NoBias l;
        l.init(rng);
        Tensor<Shape<7>, double> x(4);
        fill_normal(x, rng, 0.0, 1.0);
        auto rep = grad_check(l, x, ctx);
        INFO(rep.worst);
        CHECK(rep.max_error < 1e-7);
    }
}

TEST_CASE("Linear: save/load round trip")
{
    Rng rng(3);
    Tokens a, b;
    a.init(rng);
    std::stringstream s;
    io::save_state(a, s);
    io::load_state(b, s, "memory");
    Tensor<Shape<5, 7>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    Tensor<Shape<5, 3>, double> ya, yb;
    Tokens::Cache c;
    Context ctx;
    a.forward(x, ya, c, ctx);
    b.forward(x, yb, c, ctx);
    for (std::size_t i = 0; i < ya.size(); ++i) CHECK(ya[i] == yb[i]);

    // A layer of another shape refuses the stream, naming the tensor.
    LinearLayer<Shape<5, 7>, 4, true, double> other;
    std::stringstream s2;
    io::save_state(a, s2);
    CHECK_THROWS_WITH_AS(io::load_state(other, s2, "memory"), doctest::Contains("tensor 'weight' has shape (3, 7)"), io::Error);
}
