#include "parallax/layers/gelu.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"
#include "parallax/nets/sequential.hpp"
#include "golden.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <sstream>

using namespace parallax;

namespace {
double naive(double v)
{
    return 0.5 * v * (1.0 + std::erf(v / std::sqrt(2.0)));
}
}  // namespace

TEST_CASE("GELU: shapes")
{
    static_assert(Layer<GELULayer<Shape<3, 4, 5>, double>>);
    static_assert(Layer<GELULayer<Shape<7>>>);
    static_assert(LayerConfig<GELU, Shape<2, 3>>);
    static_assert(std::is_same_v<GELU::bind<Shape<8, 8, 16>>::out_shape, Shape<8, 8, 16>>);
    using Net = Sequential<Shape<6>, GELU, GELU>;
    static_assert(std::is_same_v<Net::out_shape, Shape<6>>);
    GELULayer<Shape<3, 4, 5>> l;
    CHECK(parameter_count(l) == 0);
}

TEST_CASE_TEMPLATE("GELU: forward matches a naive loop", T, float, double)
{
    Rng rng(1);
    using L = GELULayer<Shape<3, 4, 5>, T>;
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

TEST_CASE("GELU: gradients match finite differences")
{
    Rng rng(2);
    GELULayer<Shape<4, 6>, double> l;
    Tensor<Shape<4, 6>, double> x(3);
    fill_normal(x, rng, 0.0, 1.5);
    Context ctx;
    auto rep = grad_check(l, x, ctx);
    INFO(rep.worst);
    CHECK(rep.checked > 0);
    CHECK(rep.max_error < 1e-7);
}

TEST_CASE("GELU: a thread pool gives the same bits as no pool")
{
    Rng rng(3);
    using L = GELULayer<Shape<64, 64, 3>, float>;  // 9 blocks of kernels::parallel_grain
    L l;
    Tensor<Shape<64, 64, 3>, float> x(12), dy(12), y1, y2, dx1, dx2;
    fill_normal(x, rng, 0.f, 2.f);
    fill_normal(dy, rng, 0.f, 1.f);
    L::Cache c;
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

TEST_CASE("GELU: save/load round trip (nothing to store)")
{
    GELULayer<Shape<5>, double> a, b;
    std::stringstream s;
    io::save_state(a, s);
    CHECK(io::collect_state(a).empty());
    io::load_state(b, s, "memory");
    Tensor<Shape<5>, double> x(2), ya, yb;
    Rng rng(4);
    fill_normal(x, rng, 0.0, 1.0);
    GELULayer<Shape<5>, double>::Cache c;
    Context ctx;
    a.forward(x, ya, c, ctx);
    b.forward(x, yb, c, ctx);
    for (std::size_t i = 0; i < ya.size(); ++i) CHECK(ya[i] == yb[i]);
}

TEST_CASE("GELU: golden values from PyTorch (scripts/make_golden_norms.py)")
{
    const auto g = golden::load(PARALLAX_TEST_DATA_DIR "/golden_gelu.txt");
    const auto& gx = g.at("x");
    const std::size_t n = gx.values.size();
    REQUIRE(n == 37 * 5);
    using L = GELULayer<Shape<5>, float>;
    L l;
    Tensor<Shape<5>, float> x(37), y, dy(37), dx;
    for (std::size_t i = 0; i < n; ++i) {
        x[i] = float(gx.values[i]);
        dy[i] = float(g.at("dy").values[i]);
    }
    L::Cache c;
    Context ctx;
    l.forward(x, y, c, ctx);
    l.backward(x, y, dy, dx, c, ctx);
    golden::check_close(y.data(), g.at("y"), 1e-5);
    golden::check_close(dx.data(), g.at("dx"), 1e-5);
}
