#include "parallax/layers/drop_path.hpp"

#include "dropout_checks.hpp"
#include "layer_checks.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax;

using DP = DropPathLayer<Shape<4, 3>, double>;

TEST_CASE("DropPath: shapes")
{
    static_assert(Layer<DP>);
    static_assert(Layer<DropPathLayer<Shape<64, 96>>>);
    static_assert(LayerConfig<DropPath, Shape<16, 96>>);
    static_assert(std::is_same_v<DropPath::bind<Shape<4, 4, 2>>::out_shape, Shape<4, 4, 2>>);
    DP l;
    CHECK(parameter_count(l) == 0);
    CHECK(l.rate == 0.f);  // timm's default drop_prob
}

TEST_CASE("DropPath: forward is timm's x / keep * floor(keep + U) per sample; identity at rate 0 and in eval")
{
    Rng rng(1);
    DP l;
    l.rate = 0.4f;
    Tensor<Shape<4, 3>, double> x(16), y;
    fill_normal(x, rng, 0.0, 1.0);
    DP::Cache c;
    Context ctx{Mode::train, nullptr, Rng(9)};
    const Context before = ctx;
    l.forward(x, y, c, ctx);
    CHECK(ctx.calls == 1);
    const Rng call = before.rng.split(before.calls);
    const double keep = 1.0 - double(0.4f);
    std::size_t dropped = 0;
    for (std::size_t b = 0; b < 16; ++b) {
        Rng r = call.split(b);
        const double mask = std::floor(keep + double(r.uniform()));
        dropped += mask == 0.0;
        for (std::size_t i = 0; i < 4; ++i)
            for (std::size_t j = 0; j < 3; ++j) CHECK(y(b, i, j) == doctest::Approx(x(b, i, j) / keep * mask).epsilon(1e-15));
    }
    CHECK(dropped > 0);  // this seed drops some samples and keeps others
    CHECK(dropped < 16);

    Context eval{Mode::eval, nullptr, Rng(9)};
    l.forward(x, y, c, eval);
    CHECK(eval.calls == 0);
    for (std::size_t i = 0; i < x.size(); ++i) CHECK(y[i] == x[i]);
    l.rate = 0.f;
    l.forward(x, y, c, ctx);
    CHECK(ctx.calls == 2);  // identity, but the draw is taken
    for (std::size_t i = 0; i < x.size(); ++i) CHECK(y[i] == x[i]);
    l.rate = 1.f;
    CHECK_THROWS_AS(l.forward(x, y, c, ctx), parallax::Error);
}

TEST_CASE("DropPath: the dropped fraction of samples is the rate")
{
    DropPathLayer<Shape<2>, float> l;
    l.rate = 0.1f;
    Tensor<Shape<2>, float> x(20000), y;
    x.fill(1.f);
    DropPathLayer<Shape<2>, float>::Cache c;
    Context ctx{Mode::train, nullptr, Rng(11)};
    l.forward(x, y, c, ctx);
    double dropped = 0, sum = 0;
    bool whole = true;  // the whole sample shares one mask
    for (std::size_t b = 0; b < x.batch(); ++b) {
        dropped += y(b, 0) == 0.f;
        whole = whole && y(b, 0) == y(b, 1);
        sum += y(b, 0);
    }
    CHECK(whole);
    CHECK(dropped / 20000 == doctest::Approx(0.1).epsilon(0.12));  // sd 0.0021 = 2% of 0.1
    CHECK(sum / 20000 == doctest::Approx(1.0).epsilon(0.01));
}

TEST_CASE("DropPath: the noise depends on the seed and the call order, not on the thread count")
{
    dropout_checks::check_noise_is_seeded<DropPathLayer<Shape<64, 16>, float>>(0.5f, 33);
}

TEST_CASE("DropPath: a data-parallel shard (Context::first_sample) draws the whole batch's noise for its samples")
{
    dropout_checks::check_shard_draws_the_batch_noise<DropPathLayer<Shape<64, 16>, float>>(0.5f, 12, 5, 4);
}

TEST_CASE("DropPath: gradients match finite differences (train and eval)")
{
    Rng rng(4);
    DP l;
    l.rate = 0.4f;
    const auto x = layer_checks::random_input<Shape<4, 3>>(8, rng);
    layer_checks::check_gradients_in_both_modes(l, x, 9, 96, 1e-8, 96);
}

TEST_CASE("DropPath: save/load round trip (nothing to store)") { dropout_checks::check_nothing_to_store<DP>(); }
