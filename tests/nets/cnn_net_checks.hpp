// The checks tests/nets/cnn_unet_test.cpp and cnn_encoder_decoder_test.cpp share: the two nets are one
// template (nets/detail/cnn_net.hpp), so each test file states what differs (names, counts) and runs
// the same run / gradient / round-trip checks on its own net.
#pragma once

#include "net_checks.hpp"
#include "parallax/io/serialize.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <initializer_list>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace cnn_net_checks {

using namespace parallax;

// The paper preset's parameter count and a sample of its state_dict names.
template <class Net>
void check_paper_preset(std::size_t parameters, std::initializer_list<const char*> params, std::size_t param_tensors,
                        std::initializer_list<const char*> bufs, std::size_t buffer_tensors)
{
    auto net = std::make_unique<Net>();
    CHECK(parameter_count(*net) == parameters);
    std::set<std::string> names, buffers;
    net->visit_parameters([&](std::string_view n, auto&) { names.emplace(n); });
    net->visit_buffers([&](std::string_view n, auto&) { buffers.emplace(n); });
    for (const char* n : params) CHECK_MESSAGE(names.count(n) == 1, n);
    CHECK(names.size() == param_tensors);
    for (const char* n : bufs) CHECK_MESSAGE(buffers.count(n) == 1, n);
    CHECK(buffers.size() == buffer_tensors);
}

// Runs at 64x64; encode + decode equals forward; the direction matters; backward refuses a decode-only
// cache; forward + backward allocate nothing once sized, with and without a pool.
template <class Net>
void check_runs()
{
    auto net = std::make_unique<Net>();
    Rng rng(1);
    net->init(rng);
    Tensor<typename Net::in_shape> image(2), y, y2, dy;
    fill_uniform(image, rng, 0.f, 1.f);
    typename Net::Cache c;
    Context ctx;
    net->forward(image, 1.f, y, c, ctx);
    REQUIRE(y.batch() == 2);
    for (float v : y) REQUIRE((v > 0.f && v < 1.f));

    typename Net::Latent z;
    typename Net::Cache c2;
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

// Central differences on the named parameters of a small double net, in eval and train mode.
template <class Tiny>
void check_gradients(const std::vector<std::string>& which)
{
    Tiny net;
    Rng rng(2);
    net.init(rng);
    Tensor<typename Tiny::in_shape, double> x(3);
    fill_uniform(x, rng, 0.0, 1.0);
    for (const Mode mode : {Mode::eval, Mode::train}) {
        CAPTURE(int(mode));
        const auto rep = net_checks::parameter_grad_check(net, x, 1.0, mode, which);
        INFO(rep.worst);
        CHECK(rep.checked >= 40);
        CHECK(rep.max_error < 1e-6);
    }
}

// Parameters and buffers survive save_state / load_state: the copy computes the same output.
template <class Tiny>
void check_round_trip()
{
    Tiny a, b;
    Rng rng(3);
    a.init(rng);
    fill_uniform(a.encoder.conv2.norm1.running_var, rng, 0.5, 2.0);
    std::stringstream s;
    io::save_state(a, s);
    io::load_state(b, s, "memory");
    Tensor<typename Tiny::in_shape, double> x(2), ya, yb;
    fill_uniform(x, rng, 0.0, 1.0);
    typename Tiny::Cache c;
    Context ctx;
    a.forward(x, 1.0, ya, c, ctx);
    b.forward(x, 1.0, yb, c, ctx);
    for (std::size_t i = 0; i < ya.size(); ++i) CHECK(ya[i] == yb[i]);
}

}  // namespace cnn_net_checks
