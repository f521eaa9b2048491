#include "parallax/layers/up_conv.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "naive_cnn.hpp"
#include "round_trip.hpp"

#include <doctest/doctest.h>

#include <string>
#include <vector>

using namespace parallax;

using Up = UpConvLayer<Shape<3, 2, 4>, 3, double>;

namespace {
void randomise(Up& u, Rng& rng)
{
    u.init(rng);
    fill_uniform(u.norm2.weight.value, rng, 0.5, 1.5);
    fill_normal(u.norm2.bias.value, rng, 0.0, 0.5);
    fill_normal(u.norm2.running_mean, rng, 0.0, 0.3);
    fill_uniform(u.norm2.running_var, rng, 0.5, 2.0);
}
}  // namespace

TEST_CASE("UpConv: shapes, parameter and buffer names")
{
    static_assert(Layer<Up>);
    static_assert(LayerConfig<UpConv<448>, Shape<4, 4, 896>>);
    static_assert(std::is_same_v<Up::out_shape, Shape<6, 4, 3>>);
    static_assert(std::is_same_v<UpConv<448>::bind<Shape<4, 4, 896>>::out_shape, Shape<8, 8, 448>>);
    Up u;
    CHECK(parameter_count(u) == (3 * 4 * 9 + 3) + 2 * 3);
    std::vector<std::string> names, buffers;
    u.visit_parameters([&](std::string_view n, auto&) { names.emplace_back(n); });
    u.visit_buffers([&](std::string_view n, auto&) { buffers.emplace_back(n); });
    CHECK(names == std::vector<std::string>{"up.1.weight", "up.1.bias", "up.2.weight", "up.2.bias"});
    CHECK(buffers == std::vector<std::string>{"up.2.running_mean", "up.2.running_var"});
}

TEST_CASE("UpConv: forward matches upsample, conv, BN, ReLU written out (eval and train)")
{
    Rng rng(1);
    Up u;
    randomise(u, rng);
    Tensor<Shape<3, 2, 4>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    for (const bool train : {false, true}) {
        CAPTURE(train);
        Up::Cache c;
        Context ctx{train ? Mode::train : Mode::eval, nullptr, Rng(0)};
        Tensor<Shape<6, 4, 3>, double> y;
        auto n2 = u.norm2;
        u.forward(x, y, c, ctx);
        auto h = naive::conv(naive::upsample2x(naive::from(x)), u.conv1.weight.data(), u.conv1.bias.data(), 3, 3);
        h = naive::relu(naive::batch_norm(h, n2.weight.data(), n2.bias.data(), n2.running_mean.data(), n2.running_var.data(), train));
        REQUIRE(y.size() == h.v.size());
        for (std::size_t i = 0; i < y.size(); ++i) CHECK(y[i] == doctest::Approx(h.v[i]).epsilon(1e-10));
    }
}

TEST_CASE("UpConv: gradients match finite differences (eval and train)")
{
    Rng rng(2);
    Up u;
    randomise(u, rng);
    Tensor<Shape<3, 2, 4>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    for (const bool train : {false, true}) {
        CAPTURE(train);
        Context ctx{train ? Mode::train : Mode::eval, nullptr, Rng(0)};
        const auto rep = grad_check(u, x, ctx, 1e-6, 24);
        INFO(rep.worst);
        CHECK(rep.max_error < 1e-6);
    }
}

TEST_CASE("UpConv: save/load round trip keeps parameters and running statistics")
{
    Rng rng(3);
    Up a;
    randomise(a, rng);
    Tensor<Shape<3, 2, 4>, double> x(1);
    fill_normal(x, rng, 0.0, 1.0);
    check_round_trip(a, x, [](Up& l, const Tensor<Shape<3, 2, 4>, double>& in) {
        Up::Cache c;
        Context ctx;
        Tensor<Shape<6, 4, 3>, double> y;
        l.forward(in, y, c, ctx);
        return y;
    });
}
