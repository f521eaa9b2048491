#include "parallax/layers/dropout.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <sstream>

using namespace parallax;

using Drop = DropoutLayer<Shape<6, 5>, double>;

TEST_CASE("Dropout: shapes")
{
    static_assert(Layer<Drop>);
    static_assert(Layer<DropoutLayer<Shape<8, 8, 3>>>);
    static_assert(LayerConfig<Dropout, Shape<16, 96>>);
    static_assert(std::is_same_v<Dropout::bind<Shape<4, 4, 2>>::out_shape, Shape<4, 4, 2>>);
    Drop l;
    CHECK(parameter_count(l) == 0);
    CHECK(l.rate == 0.5f);  // torch.nn.Dropout()
}

TEST_CASE("Dropout: train forward matches a naive loop over the documented draws; eval is the identity")
{
    Rng rng(1);
    Drop l;
    l.rate = 0.3f;
    Tensor<Shape<6, 5>, double> x(4), y;
    fill_normal(x, rng, 0.0, 1.0);
    Drop::Cache c;
    Context ctx{Mode::train, nullptr, Rng(42)};
    ctx.calls = 5;
    const Context before = ctx;
    l.forward(x, y, c, ctx);
    CHECK(ctx.calls == 6);  // one draw per train call

    // Naive: the call's stream is rng.split(calls), sample b's is its split(b), one uniform per element.
    const Rng call = before.rng.split(before.calls);
    for (std::size_t b = 0; b < 4; ++b) {
        Rng r = call.split(b);
        for (std::size_t i = 0; i < 30; ++i) {
            const bool kept = r.uniform() < 0.7f;
            const double want = kept ? x(b, i / 5, i % 5) / double(0.7f) : 0.0;
            CHECK(y(b, i / 5, i % 5) == doctest::Approx(want).epsilon(1e-15));
        }
    }

    Context eval{Mode::eval, nullptr, Rng(42)};
    l.forward(x, y, c, eval);
    CHECK(eval.calls == 0);  // eval draws nothing
    for (std::size_t i = 0; i < x.size(); ++i) CHECK(y[i] == x[i]);

    // Rate 0 is the identity but still takes its draw; rate 1 zeroes everything, as PyTorch.
    l.rate = 0.f;
    l.forward(x, y, c, ctx);
    CHECK(ctx.calls == 7);
    for (std::size_t i = 0; i < x.size(); ++i) CHECK(y[i] == x[i]);
    l.rate = 1.f;
    l.forward(x, y, c, ctx);
    for (std::size_t i = 0; i < x.size(); ++i) CHECK(y[i] == 0.0);
    l.rate = 1.5f;
    CHECK_THROWS_AS(l.forward(x, y, c, ctx), parallax::Error);
}

TEST_CASE("Dropout: the kept fraction is 1 - rate and the mean is preserved")
{
    DropoutLayer<Shape<100, 100>, float> l;
    l.rate = 0.25f;
    Tensor<Shape<100, 100>, float> x(4), y;
    x.fill(1.f);
    DropoutLayer<Shape<100, 100>, float>::Cache c;
    Context ctx{Mode::train, nullptr, Rng(7)};
    l.forward(x, y, c, ctx);
    double kept = 0, sum = 0;
    for (std::size_t i = 0; i < y.size(); ++i) {
        kept += y[i] != 0.f;
        sum += y[i];
    }
    CHECK(kept / double(y.size()) == doctest::Approx(0.75).epsilon(0.01));  // sd 0.002
    CHECK(sum / double(y.size()) == doctest::Approx(1.0).epsilon(0.01));
}

TEST_CASE("Dropout: the noise depends on the seed and the call order, not on the thread count")
{
    Rng rng(2);
    DropoutLayer<Shape<32, 32, 8>, float> l;
    l.rate = 0.4f;
    Tensor<Shape<32, 32, 8>, float> x(9), y1, y2, y3;
    fill_normal(x, rng, 0.f, 1.f);
    DropoutLayer<Shape<32, 32, 8>, float>::Cache c;
    ThreadPool pool(2);
    Context serial{Mode::train, nullptr, Rng(3)}, parallel{Mode::train, &pool, Rng(3)};
    l.forward(x, y1, c, serial);
    l.forward(x, y2, c, parallel);
    bool same = true;
    for (std::size_t i = 0; i < y1.size(); ++i) same = same && y1[i] == y2[i];
    CHECK(same);
    l.forward(x, y3, c, serial);  // the next call draws new noise
    bool differs = false;
    for (std::size_t i = 0; i < y1.size(); ++i) differs = differs || y1[i] != y3[i];
    CHECK(differs);
}

TEST_CASE("Dropout: gradients match finite differences (train and eval)")
{
    Rng rng(4);
    Drop l;
    l.rate = 0.3f;
    Tensor<Shape<6, 5>, double> x(3);
    fill_normal(x, rng, 0.0, 1.0);
    for (Mode mode : {Mode::train, Mode::eval}) {
        Context ctx{mode, nullptr, Rng(5)};
        auto rep = grad_check(l, x, ctx, 1e-6, 90);
        INFO(rep.worst);
        CHECK(rep.checked == 90);
        CHECK(rep.max_error < 1e-8);
    }
}

TEST_CASE("Dropout: save/load round trip (nothing to store)")
{
    Drop a, b;
    std::stringstream s;
    io::save_state(a, s);
    CHECK(io::collect_state(a).empty());
    io::load_state(b, s, "memory");
    CHECK(b.rate == a.rate);
}
