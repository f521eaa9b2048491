#include "parallax/layers/cnn_head.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "layer_checks.hpp"
#include "naive_cnn.hpp"
#include "round_trip.hpp"

#include <doctest/doctest.h>

#include <string>
#include <vector>

using namespace parallax;
using namespace layer_checks;

using Head = CnnHeadLayer<Shape<4, 5, 6>, 3, double>;

TEST_CASE("CnnHead: shapes and names")
{
    static_assert(Layer<Head>);
    static_assert(LayerConfig<CnnHead<>, Shape<64, 64, 56>>);
    static_assert(std::is_same_v<CnnHead<>::bind<Shape<64, 64, 56>>::out_shape, Shape<64, 64, 3>>);
    Head h;
    CHECK(parameter_count(h) == 3 * 6 + 3);
    CHECK(parameter_names(h) == std::vector<std::string>{"weight", "bias"});
}

TEST_CASE("CnnHead: forward is sigmoid(conv1x1(x) + b)")
{
    Rng rng(1);
    Head h;
    h.init(rng);
    const auto x = random_input<Shape<4, 5, 6>>(2, rng, 2.0);
    Tensor<Shape<4, 5, 3>, double> y;
    Head::Cache c;
    Context ctx;
    h.forward(x, y, c, ctx);
    const auto want = naive::sigmoid(naive::conv(naive::from(x), h.conv.weight.data(), h.conv.bias.data(), 3, 1));
    REQUIRE(y.size() == want.v.size());
    for (std::size_t i = 0; i < y.size(); ++i) CHECK(y[i] == doctest::Approx(want.v[i]).epsilon(1e-12));
}

TEST_CASE("CnnHead: gradients match finite differences")
{
    Rng rng(2);
    Head h;
    h.init(rng);
    fill_normal(h.conv.weight.value, rng, 0.0, 1.0);
    const auto x = random_input<Shape<4, 5, 6>>(2, rng);
    Context ctx;
    const auto rep = grad_check(h, x, ctx, 1e-6, 32);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-7);
}

TEST_CASE("CnnHead: save/load round trip")
{
    Rng rng(3);
    Head a;
    a.init(rng);
    check_round_trip(a, random_input<Shape<4, 5, 6>>(1, rng), eval_forward<Head>);
}
