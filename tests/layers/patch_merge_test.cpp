#include "parallax/layers/patch_merge.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "round_trip.hpp"

#include <cmath>

using namespace parallax;
using Merge = PatchMergeLayer<Shape<4, 6, 3>, 0, double>;

TEST_CASE("PatchMerge: shapes")
{
    static_assert(Layer<Merge>);
    static_assert(std::is_same_v<Merge::out_shape, Shape<2, 3, 6>>);
    static_assert(std::is_same_v<PatchMerge<>::bind<Shape<32, 32, 96>>::out_shape, Shape<16, 16, 192>>);
    Merge m;
    CHECK(parameter_count(m) == 2 * 12 + 6 * 12);   // LayerNorm(4C) + Linear(4C -> 2C, no bias)
}

TEST_CASE("PatchMerge: forward matches timm's x0, x1, x2, x3 order")
{
    Rng rng(1);
    Merge m;
    m.init(rng);
    fill_normal(m.reduction.weight.value, rng, 0.0, 1.0);
    fill_normal(m.norm.bias.value, rng, 0.0, 1.0);
    Tensor<Shape<4, 6, 3>, double> x(2);
    Tensor<Merge::out_shape, double> y;
    fill_normal(x, rng, 0.0, 1.0);
    Merge::Cache c;
    Context ctx;
    m.forward(x, y, c, ctx);
    for (std::size_t b = 0; b < 2; ++b)
        for (std::size_t i = 0; i < 2; ++i)
            for (std::size_t j = 0; j < 3; ++j) {
                // x0 = x[0::2, 0::2], x1 = x[1::2, 0::2], x2 = x[0::2, 1::2], x3 = x[1::2, 1::2]
                const std::size_t dr[4] = {0, 1, 0, 1}, dc[4] = {0, 0, 1, 1};
                double v[12], mean = 0, var = 0;
                for (std::size_t q = 0; q < 4; ++q)
                    for (std::size_t ch = 0; ch < 3; ++ch) v[q * 3 + ch] = x(b, 2 * i + dr[q], 2 * j + dc[q], ch);
                for (double e : v) mean += e / 12;
                for (double e : v) var += (e - mean) * (e - mean) / 12;
                for (std::size_t o = 0; o < 6; ++o) {
                    double acc = 0;
                    for (std::size_t k = 0; k < 12; ++k)
                        acc += m.reduction.weight.value(0, o, k) * ((v[k] - mean) / std::sqrt(var + 1e-5) + m.norm.bias.value[k]);
                    CHECK(y(b, i, j, o) == doctest::Approx(acc).epsilon(1e-10));
                }
            }
}

TEST_CASE("PatchMerge: gradients match finite differences")
{
    Rng rng(2);
    Merge m;
    m.init(rng);
    fill_normal(m.reduction.weight.value, rng, 0.0, 1.0);
    Tensor<Shape<4, 6, 3>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    Context ctx;
    const auto rep = grad_check(m, x, ctx);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-6);
}

TEST_CASE("PatchMerge: save/load round trip")
{
    Rng rng(3);
    Merge m;
    m.init(rng);
    Tensor<Shape<4, 6, 3>, double> x(1);
    fill_normal(x, rng, 0.0, 1.0);
    check_round_trip(m, x, [](Merge& l, const auto& in) {
        Tensor<Merge::out_shape, double> y;
        Merge::Cache c;
        Context ctx;
        l.forward(in, y, c, ctx);
        return y;
    });
}
