// tests/layers/backward_parameters_check.hpp: a layer's backward_parameters (the backward of a net's
// first layer, which computes no input gradient) must accumulate the very bits backward does.
#pragma once

#include "parallax/autodiff/param.hpp"
#include "parallax/core/random.hpp"
#include "parallax/layers/concepts.hpp"

#include <doctest/doctest.h>

#include <string>
#include <string_view>
#include <vector>

template <class L, class T>
void check_backward_parameters(L& layer, const parallax::Tensor<typename L::in_shape, T>& x, parallax::Context ctx)
{
    using namespace parallax;
    typename L::Cache c;
    Tensor<typename L::out_shape, T> y, dy(x.batch());
    Rng rng(77);
    fill_normal(dy, rng, T(0), T(1));
    auto grads = [&] {
        std::vector<T> g;
        layer.visit_parameters([&](std::string_view, auto& p) { g.insert(g.end(), p.grad.data(), p.grad.data() + p.grad.size()); });
        return g;
    };
    zero_grad(layer);
    Context a = ctx;
    layer.forward(x, y, c, a);
    Tensor<typename L::in_shape, T> dx;
    layer.backward(x, y, dy, dx, c, a);
    const auto full = grads();
    zero_grad(layer);
    Context b = ctx;
    layer.forward(x, y, c, b);
    layer.backward_parameters(x, y, dy, c, b);
    const auto only = grads();
    REQUIRE(full.size() == only.size());
    CHECK(full == only);
    bool nonzero = false;
    for (T v : full) nonzero = nonzero || v != T(0);
    CHECK(nonzero);
}
