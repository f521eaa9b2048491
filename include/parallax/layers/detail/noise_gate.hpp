// parallax/layers/detail/noise_gate.hpp: when Dropout and DropPath draw noise, and their identity
// path otherwise (implementation only).
//
// Both are the identity in eval mode and at rate 0, and both take ctx.next_rng() on every train call,
// even at rate 0, so one layer's rate never shifts another layer's noise. Written once so the two
// cannot drift apart on that rule.
//   const auto call = detail::noise_or_copy(x, y, rate, ctx);   // y = x and nullopt when no noise
//   cache.active = call.has_value();
#pragma once

#include "parallax/core/context.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/tensor.hpp"

#include <algorithm>
#include <optional>

namespace parallax::detail {

// Resizes y to x's batch; returns the call's Rng when noise is to be drawn, else writes y = x.
template <class S, class T>
std::optional<Rng> noise_or_copy(const Tensor<S, T>& x, Tensor<S, T>& y, float rate, Context& ctx)
{
    y.resize(x.batch());
    std::optional<Rng> call;
    if (ctx.training()) call = ctx.next_rng();
    if (!call || rate == 0.f) {
        std::copy_n(x.data(), x.size(), y.data());
        return std::nullopt;
    }
    return call;
}

}  // namespace parallax::detail
