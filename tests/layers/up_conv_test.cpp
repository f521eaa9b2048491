#include "parallax/layers/up_conv.hpp"

#include "layer_checks.hpp"
#include "naive_cnn.hpp"
#include "round_trip.hpp"

#include <doctest/doctest.h>

#include <string>
#include <vector>

using namespace parallax;
using namespace layer_checks;

using Up = UpConvLayer<Shape<3, 2, 4>, 3, double>;

namespace {
void randomise(Up& u, Rng& rng)
{
    u.init(rng);
    randomise_norm(u.norm2, rng);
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
    CHECK(parameter_names(u) == std::vector<std::string>{"up.1.weight", "up.1.bias", "up.2.weight", "up.2.bias"});
    CHECK(buffer_names(u) == std::vector<std::string>{"up.2.running_mean", "up.2.running_var"});
}

TEST_CASE("UpConv: forward matches upsample, conv, BN, ReLU written out (eval and train)")
{
    Rng rng(1);
    Up u;
    randomise(u, rng);
    const auto x = random_input<Shape<3, 2, 4>>(2, rng);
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
    const auto x = random_input<Shape<3, 2, 4>>(2, rng);
    check_gradients_in_both_modes(u, x, 0, 24, 1e-6);
}

TEST_CASE("UpConv: save/load round trip keeps parameters and running statistics")
{
    Rng rng(3);
    Up a;
    randomise(a, rng);
    const auto x = random_input<Shape<3, 2, 4>>(1, rng);
    check_round_trip(a, x, eval_forward<Up>);
}
