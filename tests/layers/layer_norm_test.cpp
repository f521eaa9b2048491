#include "parallax/layers/layer_norm.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"
#include "golden.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <sstream>

using namespace parallax;

using Tokens = LayerNormLayer<Shape<5, 7>, double>;

namespace {
template <class L>
void randomise(L& l, Rng& rng)
{
    fill_uniform(l.weight.value, rng, typename L::value_type(0.5), typename L::value_type(1.5));
    fill_normal(l.bias.value, rng, typename L::value_type(0), typename L::value_type(1));
}
}  // namespace

TEST_CASE("LayerNorm: shapes and initial values")
{
    static_assert(Layer<Tokens>);
    static_assert(Layer<LayerNormLayer<Shape<16>>>);
    static_assert(Layer<LayerNormLayer<Shape<4, 4, 8>, double>>);
    static_assert(LayerConfig<LayerNorm, Shape<64, 96>>);
    static_assert(std::is_same_v<LayerNorm::bind<Shape<64, 96>>::out_shape, Shape<64, 96>>);
    static_assert(Tokens::features == 7 && Tokens::rows_per_sample == 5);
    Tokens l;
    CHECK(parameter_count(l) == 14);
    for (std::size_t i = 0; i < 7; ++i) {
        CHECK(l.weight.value[i] == 1.0);  // torch: weight 1, bias 0
        CHECK(l.bias.value[i] == 0.0);
    }
    CHECK(l.eps == doctest::Approx(1e-5));
}

TEST_CASE("LayerNorm: forward matches a naive loop")
{
    Rng rng(1);
    Tokens l;
    randomise(l, rng);
    Tensor<Shape<5, 7>, double> x(3), y;
    fill_normal(x, rng, 2.0, 3.0);
    Tokens::Cache c;
    Context ctx;
    l.forward(x, y, c, ctx);
    REQUIRE(y.batch() == 3);
    for (std::size_t b = 0; b < 3; ++b)
        for (std::size_t t = 0; t < 5; ++t) {
            double mean = 0, var = 0;
            for (std::size_t i = 0; i < 7; ++i) mean += x(b, t, i) / 7;
            for (std::size_t i = 0; i < 7; ++i) var += (x(b, t, i) - mean) * (x(b, t, i) - mean) / 7;
            for (std::size_t i = 0; i < 7; ++i) {
                const double want = (x(b, t, i) - mean) / std::sqrt(var + 1e-5) * l.weight.value[i] + l.bias.value[i];
                CHECK(y(b, t, i) == doctest::Approx(want).epsilon(1e-12));
            }
        }
}

TEST_CASE("LayerNorm: gradients match finite differences")
{
    Rng rng(2);
    Context ctx;
    {
        Tokens l;
        randomise(l, rng);
        Tensor<Shape<5, 7>, double> x(2);
        fill_normal(x, rng, 0.5, 2.0);
        auto rep = grad_check(l, x, ctx);
        INFO(rep.worst);
        CHECK(rep.max_error < 1e-7);
    }
    {
        LayerNormLayer<Shape<9>, double> l;  // rank 1, one row per sample; SIMD body and tail
        randomise(l, rng);
        Tensor<Shape<9>, double> x(4);
        fill_normal(x, rng, 0.0, 1.0);
        auto rep = grad_check(l, x, ctx);
        INFO(rep.worst);
        CHECK(rep.max_error < 1e-7);
    }
}

TEST_CASE("LayerNorm: a thread pool gives the same output and, up to rounding, the same gradients")
{
    Rng rng(3);
    using L = LayerNormLayer<Shape<256, 48>, float>;  // 12,288 rows over several blocks
    L l;
    randomise(l, rng);
    Tensor<Shape<256, 48>, float> x(48), dy(48), y1, y2, dx1, dx2;
    fill_normal(x, rng, 1.f, 2.f);
    fill_normal(dy, rng, 0.f, 1.f);
    L::Cache c;
    ThreadPool pool(2);
    Context serial, parallel{Mode::eval, &pool};
    l.forward(x, y1, c, serial);
    l.backward(x, y1, dy, dx1, c, serial);
    const auto dw1 = l.weight.grad;
    zero_grad(l);
    l.forward(x, y2, c, parallel);
    l.backward(x, y2, dy, dx2, c, parallel);
    bool same = true;
    for (std::size_t i = 0; i < y1.size(); ++i) same = same && y1[i] == y2[i] && dx1[i] == dx2[i];
    CHECK(same);
    for (std::size_t i = 0; i < 48; ++i)
        CHECK(double(l.weight.grad[i]) == doctest::Approx(double(dw1[i])).epsilon(1e-4));

    // The same thread count gives the same bits.
    const auto dw2 = l.weight.grad;
    zero_grad(l);
    l.backward(x, y2, dy, dx2, c, parallel);
    for (std::size_t i = 0; i < 48; ++i) CHECK(l.weight.grad[i] == dw2[i]);
}

TEST_CASE("LayerNorm: save/load round trip")
{
    Rng rng(4);
    Tokens a, b;
    randomise(a, rng);
    std::stringstream s;
    io::save_state(a, s);
    io::load_state(b, s, "memory");
    Tensor<Shape<5, 7>, double> x(2), ya, yb;
    fill_normal(x, rng, 0.0, 1.0);
    Tokens::Cache c;
    Context ctx;
    a.forward(x, ya, c, ctx);
    b.forward(x, yb, c, ctx);
    for (std::size_t i = 0; i < ya.size(); ++i) CHECK(ya[i] == yb[i]);

    LayerNormLayer<Shape<5, 8>, double> other;
    std::stringstream s2;
    io::save_state(a, s2);
    CHECK_THROWS_WITH_AS(io::load_state(other, s2, "memory"), doctest::Contains("tensor 'weight' has shape (7)"), io::Error);
}

TEST_CASE("LayerNorm: golden values from PyTorch (scripts/make_golden_norms.py)")
{
    const auto g = golden::load(PARALLAX_TEST_DATA_DIR "/golden_layer_norm.txt");
    using L = LayerNormLayer<Shape<6, 10>, float>;
    L l;
    for (std::size_t i = 0; i < 10; ++i) {
        l.weight.value[i] = float(g.at("weight").values[i]);
        l.bias.value[i] = float(g.at("bias").values[i]);
    }
    Tensor<Shape<6, 10>, float> x(2), y, dy(2), dx;
    REQUIRE(g.at("x").values.size() == x.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
        x[i] = float(g.at("x").values[i]);
        dy[i] = float(g.at("dy").values[i]);
    }
    L::Cache c;
    Context ctx;
    l.forward(x, y, c, ctx);
    l.backward(x, y, dy, dx, c, ctx);
    golden::check_close(y.data(), g.at("y"), 1e-5);
    golden::check_close(dx.data(), g.at("dx"), 1e-5);
    golden::check_close(l.weight.grad.data(), g.at("dweight"), 1e-5);
    golden::check_close(l.bias.grad.data(), g.at("dbias"), 1e-5);
}
