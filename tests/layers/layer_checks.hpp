// Fixtures the layer tests with modes, buffers or noise share (ConvBlock, UpConv, CnnHead, Dropout,
// DropPath), written once: names, random inputs, BatchNorm state away from its init, an eval forward,
// and finite differences in both modes. The checks stay in each test; these only build what they check.
#pragma once

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/core/context.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/tensor.hpp"

#include <doctest/doctest.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace layer_checks {

template <class S, class T = double>
parallax::Tensor<S, T> random_input(std::size_t batch, parallax::Rng& rng, T sd = T(1))
{
    parallax::Tensor<S, T> x(batch);
    parallax::fill_normal(x, rng, T(0), sd);
    return x;
}

template <class L>
std::vector<std::string> parameter_names(L& l)
{
    std::vector<std::string> names;
    l.visit_parameters([&](std::string_view n, auto&) { names.emplace_back(n); });
    return names;
}

template <class L>
std::vector<std::string> buffer_names(L& l)
{
    std::vector<std::string> names;
    l.visit_buffers([&](std::string_view n, auto&) { names.emplace_back(n); });
    return names;
}

// A BatchNorm's affine parameters and running statistics moved off their init (1, 0, 0, 1), so a
// forward that ignored one of them would fail its test.
template <class Norm>
void randomise_norm(Norm& n, parallax::Rng& rng)
{
    parallax::fill_uniform(n.weight.value, rng, 0.5, 1.5);
    parallax::fill_normal(n.bias.value, rng, 0.0, 0.5);
    parallax::fill_normal(n.running_mean, rng, 0.0, 0.3);
    parallax::fill_uniform(n.running_var, rng, 0.5, 2.0);
}

// The eval output of a fresh cache and context: what a save/load round trip must reproduce (the
// running statistics count there).
template <class L>
parallax::Tensor<typename L::out_shape, typename L::value_type> eval_forward(L& l,
                                                                            const parallax::Tensor<typename L::in_shape, typename L::value_type>& x)
{
    typename L::Cache c;
    parallax::Context ctx;
    parallax::Tensor<typename L::out_shape, typename L::value_type> y;
    l.forward(x, y, c, ctx);
    return y;
}

// grad_check in eval, then in train (a train forward moves BatchNorm's running statistics, so the
// order is fixed), each from a context seeded with `seed`. `checked`, when not 0, is the exact count
// of checked elements to expect.
template <class L>
void check_gradients_in_both_modes(L& l, const parallax::Tensor<typename L::in_shape, typename L::value_type>& x,
                                   std::uint64_t seed, std::size_t samples, double tolerance, std::size_t checked = 0)
{
    for (const parallax::Mode mode : {parallax::Mode::eval, parallax::Mode::train}) {
        CAPTURE(int(mode));
        parallax::Context ctx{mode, nullptr, parallax::Rng(seed)};
        const auto rep = parallax::grad_check(l, x, ctx, 1e-6, samples);
        INFO(rep.worst);
        if (checked) CHECK(rep.checked == checked);
        CHECK(rep.max_error < tolerance);
    }
}

}  // namespace layer_checks
