// parallax/optim/concepts.hpp: the one optimizer contract (SGD, Adam, AdamW and any user optimizer).
//
// An optimizer owns its state, updates the Params it was built from on step(), zeroes their grads on
// zero_grad(), has lr per parameter group, and exposes its state to checkpoints through
// visit_state(f): f(std::string_view name, std::span<T>) for buffers, f(name, std::span<uint64_t>)
// for counters; writing into the spans restores it.
//   template <parallax::optim::Optimizer O> void train_step(O& opt) { opt.step(); opt.zero_grad(); }
//   static_assert(parallax::optim::Optimizer<parallax::optim::AdamW<float>>);
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace parallax::optim {

template <class O>
concept Optimizer = requires { typename O::value_type; }
    && requires(O& o, const O& co, std::size_t g, double lr) {
           o.step();
           o.zero_grad();
           o.set_lr(g, lr);
           o.set_lr(lr);
           { co.lr(g) } -> std::convertible_to<double>;
           { co.group_count() } -> std::convertible_to<std::size_t>;
           o.visit_state([](std::string_view, auto) {});
       };

}  // namespace parallax::optim
