// The four checks every element-wise activation layer (ReLU, GELU, Tanh, Sigmoid) gets, written once:
// each test file passes its layer config and a naive double-precision reference of the function.
#pragma once

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"
#include "parallax/nets/sequential.hpp"

#include <doctest/doctest.h>

#include <sstream>
#include <type_traits>

namespace activation_checks {

using namespace parallax;

template <class Config, ShapeType S, class T = float>
using layer = typename Config::template bind<S, T>;

template <class Config>
void shapes()
{
    static_assert(Layer<layer<Config, Shape<3, 4, 5>, double>>);
    static_assert(Layer<layer<Config, Shape<7>>>);
    static_assert(LayerConfig<Config, Shape<2, 3>>);
    static_assert(std::is_same_v<typename layer<Config, Shape<8, 8, 16>>::out_shape, Shape<8, 8, 16>>);
    static_assert(std::is_same_v<typename Sequential<Shape<6>, Config, Config>::out_shape, Shape<6>>);
    layer<Config, Shape<3, 4, 5>> l;
    CHECK(parameter_count(l) == 0);
}

template <class Config, class T, class Naive>
void forward(Naive naive)
{
    Rng rng(1);
    using L = layer<Config, Shape<3, 4, 5>, T>;
    L l;
    Tensor<Shape<3, 4, 5>, T> x(3), y;
    fill_normal(x, rng, T(0), T(2));
    x[0] = T(0);
    typename L::Cache c;
    Context ctx;
    l.forward(x, y, c, ctx);
    REQUIRE(y.batch() == 3);
    const double tol = std::is_same_v<T, float> ? 1e-6 : 1e-13;
    for (std::size_t b = 0; b < 3; ++b)
        for (std::size_t i = 0; i < 3; ++i)
            for (std::size_t j = 0; j < 4; ++j)
                for (std::size_t k = 0; k < 5; ++k)
                    CHECK(double(y(b, i, j, k)) == doctest::Approx(naive(double(x(b, i, j, k)))).epsilon(tol).scale(1));
}

template <class Config>
void gradients()
{
    Rng rng(2);
    layer<Config, Shape<4, 6>, double> l;
    Tensor<Shape<4, 6>, double> x(3);
    fill_normal(x, rng, 0.0, 1.5);
    Context ctx;
    auto rep = grad_check(l, x, ctx);
    INFO(rep.worst);
    CHECK(rep.checked > 0);
    CHECK(rep.max_error < 1e-7);
}

template <class Config>
void pool_bits()
{
    Rng rng(3);
    using L = layer<Config, Shape<64, 64, 3>, float>;  // 9 blocks of kernels::parallel_grain
    L l;
    Tensor<Shape<64, 64, 3>, float> x(12), dy(12), y1, y2, dx1, dx2;
    fill_normal(x, rng, 0.f, 2.f);
    fill_normal(dy, rng, 0.f, 1.f);
    typename L::Cache c;
    ThreadPool pool(2);
    Context serial, parallel{Mode::eval, &pool};
    l.forward(x, y1, c, serial);
    l.backward(x, y1, dy, dx1, c, serial);
    l.forward(x, y2, c, parallel);
    l.backward(x, y2, dy, dx2, c, parallel);
    bool same = true;
    for (std::size_t i = 0; i < y1.size(); ++i) same = same && y1[i] == y2[i] && dx1[i] == dx2[i];
    CHECK(same);
}

template <class Config>
void round_trip()
{
    using L = layer<Config, Shape<5>, double>;
    L a, b;
    std::stringstream s;
    io::save_state(a, s);
    CHECK(io::collect_state(a).empty());
    io::load_state(b, s, "memory");
    Tensor<Shape<5>, double> x(2), ya, yb;
    Rng rng(4);
    fill_normal(x, rng, 0.0, 1.0);
    typename L::Cache c;
    Context ctx;
    a.forward(x, ya, c, ctx);
    b.forward(x, yb, c, ctx);
    for (std::size_t i = 0; i < ya.size(); ++i) CHECK(ya[i] == yb[i]);
}

}  // namespace activation_checks
