#include "parallax/layers/patch_embed.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "round_trip.hpp"

#include <cmath>

using namespace parallax;
using Embed = PatchEmbedLayer<Shape<4, 6, 3>, 5, 2, double>;

TEST_CASE("PatchEmbed: shapes")
{
    static_assert(Layer<Embed>);
    static_assert(std::is_same_v<Embed::out_shape, Shape<2, 3, 5>>);
    static_assert(std::is_same_v<PatchEmbed<96, 2>::bind<Shape<96, 384, 3>>::out_shape, Shape<48, 192, 96>>);
    Embed e;
    CHECK(parameter_count(e) == 5 * 2 * 2 * 3 + 5 + 2 * 5);
}

TEST_CASE("PatchEmbed: forward is a stride-P conv then LayerNorm")
{
    Rng rng(1);
    Embed e;
    e.init(rng);
    fill_normal(e.norm.weight.value, rng, 1.0, 0.5);
    Tensor<Shape<4, 6, 3>, double> x(2);
    Tensor<Embed::out_shape, double> y;
    fill_normal(x, rng, 0.0, 1.0);
    Embed::Cache c;
    Context ctx;
    e.forward(x, y, c, ctx);
    for (std::size_t b = 0; b < 2; ++b)
        for (std::size_t i = 0; i < 2; ++i)
            for (std::size_t j = 0; j < 3; ++j) {
                double v[5], mean = 0, var = 0;
                for (std::size_t o = 0; o < 5; ++o) {
                    v[o] = e.proj.bias.value[o];
                    for (std::size_t ki = 0; ki < 2; ++ki)
                        for (std::size_t kj = 0; kj < 2; ++kj)
                            for (std::size_t ch = 0; ch < 3; ++ch)
                                v[o] += e.proj.weight.value(0, o, ki, kj, ch) * x(b, 2 * i + ki, 2 * j + kj, ch);
                    mean += v[o] / 5;
                }
                for (double t : v) var += (t - mean) * (t - mean) / 5;
                for (std::size_t o = 0; o < 5; ++o)
                    CHECK(y(b, i, j, o) == doctest::Approx((v[o] - mean) / std::sqrt(var + 1e-5) * e.norm.weight.value[o]).epsilon(1e-10));
            }
}

TEST_CASE("PatchEmbed: gradients match finite differences")
{
    Rng rng(2);
    Embed e;
    e.init(rng);
    Tensor<Shape<4, 6, 3>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    Context ctx;
    const auto rep = grad_check(e, x, ctx);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-6);
}

TEST_CASE("PatchEmbed: save/load round trip")
{
    Rng rng(3);
    Embed e;
    e.init(rng);
    Tensor<Shape<4, 6, 3>, double> x(1);
    fill_normal(x, rng, 0.0, 1.0);
    check_round_trip(e, x, [](Embed& l, const auto& in) {
        Tensor<Embed::out_shape, double> y;
        Embed::Cache c;
        Context ctx;
        l.forward(in, y, c, ctx);
        return y;
    });
}
