#include "parallax/nets/cnn_encoder_decoder.hpp"

#include "net_checks.hpp"
#include "parallax/io/serialize.hpp"

#include <doctest/doctest.h>

#include <memory>
#include <set>
#include <sstream>
#include <string>

using namespace parallax;

// All four thesis input sizes build (type checks only: instantiating a forward per size would cost compile time).
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<64, 64, 3>>::bottleneck_shape, Shape<4, 4, 896>>);
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<224, 224, 3>>::bottleneck_shape, Shape<14, 14, 896>>);
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<128, 384, 3>>::bottleneck_shape, Shape<8, 24, 896>>);
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<96, 384, 3>>::bottleneck_shape, Shape<6, 24, 896>>);
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<128, 384, 3>>::Level5::out_shape, Shape<16, 48, 448>>);  // SPEC §1.4 table
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<224, 224, 3>>::Level3::out_shape, Shape<112, 112, 112>>);
static_assert(std::is_same_v<CnnEncoderDecoderPaper<Shape<96, 384, 3>>::out_shape, Shape<96, 384, 3>>);
static_assert(std::is_same_v<CnnEncoderDecoderCpu<Shape<64, 64, 3>>::Head::out_shape, Shape<64, 64, 3>>);
// SPEC §1.6: the bottleneck alone, 896 x 4 x 4 at 64x64 and 896 x 2 x 2 at 32x32 (App. D).
static_assert(CnnEncoderDecoderPaper<Shape<64, 64, 3>>::Latent::feature_size == 14'336);
static_assert(CnnEncoderDecoderPaper<Shape<32, 32, 3>>::Latent::feature_size == 3'584);

using Tiny = CnnEncoderDecoder<Shape<16, 16, 3>, 2, double>;

TEST_CASE("CnnEncoderDecoder: parameter count and state_dict names of the paper preset")
{
    auto net = std::make_unique<CnnEncoderDecoderPaper<Shape<64, 64, 3>>>();
    CHECK(parameter_count(*net) == 24'843'787);  // SPEC §1.4 (every module is used)
    std::set<std::string> names, buffers;
    net->visit_parameters([&](std::string_view n, auto&) { names.emplace(n); });
    net->visit_buffers([&](std::string_view n, auto&) { buffers.emplace(n); });
    for (const char* n : {"Conv1.conv.0.weight", "Conv1.conv.1.bias", "Conv5.conv.4.weight", "image_identity_merge.merge.weight",
                          "image_identity_merge.norm.weight", "image_identity_merge.norm.bias", "Up5.up.1.weight", "Up5.up.2.bias",
                          "Small_conv5.conv.0.weight", "Small_conv2.conv.3.bias", "Conv.weight", "Conv.bias"})
        CHECK_MESSAGE(names.count(n) == 1, n);
    CHECK(names.size() == 5 * 8 + 3 + 4 * (4 + 8) + 2);
    CHECK(buffers.count("Small_conv5.conv.4.running_var") == 1);
    CHECK(buffers.count("Up2.up.2.running_mean") == 1);
    CHECK(buffers.size() == 5 * 4 + 4 * (2 + 4));
}

TEST_CASE("CnnEncoderDecoder: the CPU preset runs at 64x64; encode + decode is forward; no allocation in steady state")
{
    using Net = CnnEncoderDecoderCpu<Shape<64, 64, 3>>;
    auto net = std::make_unique<Net>();
    Rng rng(1);
    net->init(rng);
    Tensor<Shape<64, 64, 3>> image(2), y, y2, dy;
    fill_uniform(image, rng, 0.f, 1.f);
    Net::Cache c;
    Context ctx;
    net->forward(image, 1.f, y, c, ctx);
    REQUIRE(y.batch() == 2);
    for (float v : y) REQUIRE((v > 0.f && v < 1.f));

    Net::Latent z;
    Net::Cache c2;
    net->encode(image, z, c2, ctx);
    std::size_t features = 0;
    z.visit([&](std::string_view, const auto& t) { features += t.size(); });
    CHECK(features == 2 * Net::Latent::feature_size);
    net->decode(z, 1.f, y2, c2, ctx);
    for (std::size_t i = 0; i < y.size(); ++i) REQUIRE(y[i] == y2[i]);
    net->decode(z, 0.f, y2, c2, ctx);
    double diff = 0;
    for (std::size_t i = 0; i < y.size(); ++i) diff += std::abs(double(y[i]) - double(y2[i]));
    CHECK(diff > 1e-3);  // the direction token matters

    // backward refuses a cache that decode() (not forward()) filled
    dy.resize(2);
    dy.fill(1.f);
    CHECK_THROWS_AS(net->backward(image, 0.f, y2, dy, c2, ctx), parallax::Error);

    CHECK(net_checks::allocations_during([] { Tensor<Shape<8>> t(3); }) == 1);  // the counter counts
    Context train{Mode::train, nullptr, Rng(0)};
    ThreadPool pool(2);
    Context train_pool{Mode::train, &pool, Rng(0)};
    for (Context* cx : {&train, &train_pool}) {
        net->forward(image, 0.f, y, c, *cx);  // the first step sizes every buffer
        net->backward(image, 0.f, y, dy, c, *cx);
        const long n = net_checks::allocations_during([&] {
            net->forward(image, 0.f, y, c, *cx);
            net->backward(image, 0.f, y, dy, c, *cx);
        });
        CHECK(n == 0);
    }
}

TEST_CASE("CnnEncoderDecoder: parameter gradients match finite differences (Base 2, 16x16, double)")
{
    Tiny net;
    Rng rng(2);
    net.init(rng);
    Tensor<Shape<16, 16, 3>, double> x(3);
    fill_uniform(x, rng, 0.0, 1.0);
    const std::vector<std::string> which{"Conv1.conv.0.weight", "Conv3.conv.1.weight", "Conv5.conv.3.bias",
                                         "image_identity_merge.merge.weight", "image_identity_merge.norm.bias",
                                         "Up5.up.1.weight", "Small_conv5.conv.0.weight", "Up3.up.2.weight",
                                         "Small_conv2.conv.4.bias", "Conv.weight", "Conv.bias"};
    for (const Mode mode : {Mode::eval, Mode::train}) {
        CAPTURE(int(mode));
        const auto rep = net_checks::parameter_grad_check(net, x, 1.0, mode, which);
        INFO(rep.worst);
        CHECK(rep.checked >= 40);
        CHECK(rep.max_error < 1e-6);
    }
}

TEST_CASE("CnnEncoderDecoder: save/load round trip")
{
    Tiny a, b;
    Rng rng(3);
    a.init(rng);
    fill_uniform(a.encoder.conv2.norm1.running_var, rng, 0.5, 2.0);
    std::stringstream s;
    io::save_state(a, s);
    io::load_state(b, s, "memory");
    Tensor<Shape<16, 16, 3>, double> x(2), ya, yb;
    fill_uniform(x, rng, 0.0, 1.0);
    Tiny::Cache c;
    Context ctx;
    a.forward(x, 1.0, ya, c, ctx);
    b.forward(x, 1.0, yb, c, ctx);
    for (std::size_t i = 0; i < ya.size(); ++i) CHECK(ya[i] == yb[i]);
}
