#include "parallax/layers/conv_block.hpp"

#include "backward_parameters_check.hpp"
#include "layer_checks.hpp"
#include "naive_cnn.hpp"
#include "round_trip.hpp"

#include <doctest/doctest.h>

#include <string>
#include <vector>

using namespace parallax;
using namespace layer_checks;

using Block = ConvBlockLayer<Shape<5, 6, 3>, 4, double>;

namespace {
void randomise(Block& b, Rng& rng)
{
    b.init(rng);
    randomise_norm(b.norm1, rng);
    randomise_norm(b.norm4, rng);
}
}  // namespace

TEST_CASE("ConvBlock: shapes, parameter and buffer names")
{
    static_assert(Layer<Block>);
    static_assert(LayerConfig<ConvBlock<56>, Shape<64, 64, 3>>);
    static_assert(std::is_same_v<Block::out_shape, Shape<5, 6, 4>>);
    static_assert(std::is_same_v<ConvBlock<448>::bind<Shape<8, 8, 896>>::out_shape, Shape<8, 8, 448>>);
    Block b;
    // As PyTorch counts conv_block(3, 4): two convs with bias, two affine norms.
    CHECK(parameter_count(b) == (4 * 3 * 9 + 4) + 2 * 4 + (4 * 4 * 9 + 4) + 2 * 4);
    CHECK(parameter_names(b) == std::vector<std::string>{"conv.0.weight", "conv.0.bias", "conv.1.weight", "conv.1.bias",
                                                         "conv.3.weight", "conv.3.bias", "conv.4.weight", "conv.4.bias"});
    CHECK(buffer_names(b) == std::vector<std::string>{"conv.1.running_mean", "conv.1.running_var", "conv.4.running_mean",
                                                      "conv.4.running_var"});
}

TEST_CASE("ConvBlock: forward matches conv, BN, ReLU written out (eval and train)")
{
    Rng rng(1);
    Block b;
    randomise(b, rng);
    const auto x = random_input<Shape<5, 6, 3>>(2, rng);
    for (const bool train : {false, true}) {
        CAPTURE(train);
        Block::Cache c;
        Context ctx{train ? Mode::train : Mode::eval, nullptr, Rng(0)};
        Tensor<Shape<5, 6, 4>, double> y;
        auto n1 = b.norm1, n4 = b.norm4;  // the running statistics before this forward
        b.forward(x, y, c, ctx);
        auto h = naive::conv(naive::from(x), b.conv0.weight.data(), b.conv0.bias.data(), 4, 3);
        h = naive::relu(naive::batch_norm(h, n1.weight.data(), n1.bias.data(), n1.running_mean.data(), n1.running_var.data(), train));
        h = naive::conv(h, b.conv3.weight.data(), b.conv3.bias.data(), 4, 3);
        h = naive::relu(naive::batch_norm(h, n4.weight.data(), n4.bias.data(), n4.running_mean.data(), n4.running_var.data(), train));
        REQUIRE(y.size() == h.v.size());
        for (std::size_t i = 0; i < y.size(); ++i) CHECK(y[i] == doctest::Approx(h.v[i]).epsilon(1e-10));
        if (train) CHECK(b.norm4.running_mean[0] != n4.running_mean[0]);  // train forward moves the running stats
    }
}

TEST_CASE("ConvBlock: gradients match finite differences (eval and train)")
{
    Rng rng(2);
    Block b;
    randomise(b, rng);
    const auto x = random_input<Shape<5, 6, 3>>(2, rng);
    check_gradients_in_both_modes(b, x, 0, 24, 1e-6);
}

TEST_CASE("ConvBlock: backward_parameters accumulates backward's parameter gradients, bit for bit")
{
    Rng rng(4);
    Block b;
    randomise(b, rng);
    const auto x = random_input<Shape<5, 6, 3>>(2, rng);
    for (const bool train : {false, true}) check_backward_parameters(b, x, Context{train ? Mode::train : Mode::eval, nullptr, Rng(0)});
}

TEST_CASE("ConvBlock: save/load round trip keeps parameters and running statistics")
{
    Rng rng(3);
    Block a;
    randomise(a, rng);
    const auto x = random_input<Shape<5, 6, 3>>(1, rng);
    check_round_trip(a, x, eval_forward<Block>);  // eval: the output depends on the running statistics
}
