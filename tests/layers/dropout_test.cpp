#include "parallax/layers/dropout.hpp"

#include "dropout_checks.hpp"
#include "layer_checks.hpp"

#include <doctest/doctest.h>

#include <cmath>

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
    dropout_checks::check_noise_is_seeded<DropoutLayer<Shape<32, 32, 8>, float>>(0.4f, 9);
}

TEST_CASE("Dropout: a data-parallel shard (Context::first_sample) draws the whole batch's noise for its samples")
{
    dropout_checks::check_shard_draws_the_batch_noise<DropoutLayer<Shape<32, 32, 8>, float>>(0.5f, 12, 5, 4);
}

TEST_CASE("Dropout: gradients match finite differences (train and eval)")
{
    Rng rng(4);
    Drop l;
    l.rate = 0.3f;
    const auto x = layer_checks::random_input<Shape<6, 5>>(3, rng);
    layer_checks::check_gradients_in_both_modes(l, x, 5, 90, 1e-8, 90);
}

TEST_CASE("Dropout: save/load round trip (nothing to store)") { dropout_checks::check_nothing_to_store<Drop>(); }
