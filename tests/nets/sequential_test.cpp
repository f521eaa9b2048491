#include "parallax/nets/sequential.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/core/workspace.hpp"
#include "parallax/layers/linear.hpp"
#include "parallax/layers/relu.hpp"

#include <doctest/doctest.h>

#include <string>
#include <type_traits>
#include <vector>

using namespace parallax;

namespace {
template <class T>
using Net = SequentialLayer<Shape<5>, T, Linear<40>, ReLU, Linear<3>, Linear<70>, Linear<2>>;
}

TEST_CASE("Sequential: shapes are inferred from the input and parameters are named as torch.nn.Sequential's")
{
    static_assert(std::is_same_v<Net<float>::out_shape, Shape<2>>);
    static_assert(Layer<Net<float>>);
    Net<float> net;
    std::vector<std::string> names;
    net.visit_parameters([&](std::string_view n, auto&) { names.emplace_back(n); });
    CHECK(names == std::vector<std::string>{"0.weight", "0.bias", "2.weight", "2.bias", "3.weight", "3.bias", "4.weight", "4.bias"});
}

TEST_CASE("Sequential: forward and backward are the layers called one after another by hand")
{
    Net<float> net;
    Rng rng(1);
    net.init(rng);
    Tensor<Shape<5>> x(3);
    Tensor<Shape<2>> y, dy(3);
    fill_uniform(x, rng, -1.f, 1.f), fill_uniform(dy, rng, -1.f, 1.f);
    Net<float>::Cache cache;
    Context ctx{Mode::train};
    net.forward(x, y, cache, ctx);
    Tensor<Shape<5>> dx;
    net.backward(x, y, dy, dx, cache, ctx);

    // The same layers (copies of the weights, fresh gradients), chained with tensors of our own.
    auto l0 = net.get<0>();
    auto l1 = net.get<1>();
    auto l2 = net.get<2>();
    auto l3 = net.get<3>();
    auto l4 = net.get<4>();
    l0.weight.grad.zero(), l0.bias.grad.zero(), l2.weight.grad.zero(), l2.bias.grad.zero(), l3.weight.grad.zero(), l3.bias.grad.zero(), l4.weight.grad.zero(), l4.bias.grad.zero();
    Tensor<Shape<40>> a0, a1, d0, d1;
    Tensor<Shape<3>> a2, d2;
    Tensor<Shape<70>> a3, d3;
    Tensor<Shape<2>> a4;
    Tensor<Shape<5>> dx_hand;
    decltype(l0)::Cache c0;
    decltype(l1)::Cache c1;
    decltype(l2)::Cache c2;
    decltype(l3)::Cache c3;
    decltype(l4)::Cache c4;
    l0.forward(x, a0, c0, ctx), l1.forward(a0, a1, c1, ctx), l2.forward(a1, a2, c2, ctx), l3.forward(a2, a3, c3, ctx), l4.forward(a3, a4, c4, ctx);
    l4.backward(a3, a4, dy, d3, c4, ctx), l3.backward(a2, a3, d3, d2, c3, ctx), l2.backward(a1, a2, d2, d1, c2, ctx);
    l1.backward(a0, a1, d1, d0, c1, ctx), l0.backward(x, a0, d0, dx_hand, c0, ctx);
    for (std::size_t i = 0; i < y.size(); ++i) REQUIRE(y[i] == a4[i]);
    for (std::size_t i = 0; i < dx.size(); ++i) REQUIRE(dx[i] == dx_hand[i]);
    for (std::size_t i = 0; i < l0.weight.grad.size(); ++i) REQUIRE(net.get<0>().weight.grad.data()[i] == l0.weight.grad.data()[i]);
    for (std::size_t i = 0; i < l3.weight.grad.size(); ++i) REQUIRE(net.get<3>().weight.grad.data()[i] == l3.weight.grad.data()[i]);
}

TEST_CASE("Sequential: gradients match finite differences")
{
    Net<double> net;
    Rng rng(2);
    net.init(rng);
    Tensor<Shape<5>, double> x(4);
    fill_normal(x, rng, 0.0, 1.0);
    Context ctx;
    const auto rep = grad_check(net, x, ctx);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-7);
}

TEST_CASE("Sequential: backward holds its activation gradients in two workspace buffers of the largest output, and no more")
{
    Net<float> net;
    Rng rng(3);
    net.init(rng);
    Tensor<Shape<5>> x(3), dx;
    Tensor<Shape<2>> y, dy(3);
    fill_uniform(x, rng, -1.f, 1.f), fill_uniform(dy, rng, -1.f, 1.f);
    Net<float>::Cache cache;
    Context ctx{Mode::train};
    Workspace& w = Workspace::this_thread();
    w.trim();
    net.forward(x, y, cache, ctx);
    net.backward(x, y, dy, dx, cache, ctx);
    // Linear and ReLU take no scratch of their own: the plan is 2 x (70 floats x 3 samples), each
    // rounded up to 64 bytes (840 -> 896), instead of one gradient tensor per layer kept in the cache.
    CHECK(w.high_water_bytes() == 2 * 896);
    CHECK(w.capacity_bytes() == w.high_water_bytes());
    const std::size_t allocations = w.allocations();
    for (int i = 0; i < 3; ++i) {
        net.forward(x, y, cache, ctx);
        net.backward(x, y, dy, dx, cache, ctx);
    }
    CHECK(w.allocations() == allocations);  // steady state: none
}
