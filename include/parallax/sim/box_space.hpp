// parallax/sim/box_space.hpp: observation and action spaces as bounds over a compile-time shape.
//
// `Box<S>` holds one [low, high] pair per element (Gymnasium's Box), `UniformBox<S>` one pair for
// all elements (an image in [0, 1]). Both are literal types, so an environment exposes them as
// `static constexpr` members and an agent checks shapes and bounds with static_assert.
//   static constexpr parallax::sim::Box<parallax::Shape<2>> space{{-1.f, 0.f}, {1.f, 5.f}};
//   static_assert(space.low[0] == -1.f && decltype(space)::size == 2);
#pragma once

#include "parallax/core/shape.hpp"

#include <algorithm>
#include <array>
#include <cstddef>

namespace parallax::sim {

template <ShapeType S, class T = float>
struct Box {
    using shape = S;
    using value_type = T;
    static constexpr std::size_t size = S::size;
    std::array<T, S::size> low{};
    std::array<T, S::size> high{};

    constexpr bool contains(const T* x) const noexcept
    {
        for (std::size_t i = 0; i < size; ++i)
            if (!(x[i] >= low[i] && x[i] <= high[i])) return false;  // NaN is outside
        return true;
    }
    constexpr void clip(T* x) const noexcept
    {
        for (std::size_t i = 0; i < size; ++i) x[i] = std::clamp(x[i], low[i], high[i]);
    }
};

template <ShapeType S, class T = float>
struct UniformBox {
    using shape = S;
    using value_type = T;
    static constexpr std::size_t size = S::size;
    T low{};
    T high{};

    constexpr bool contains(const T* x) const noexcept
    {
        for (std::size_t i = 0; i < size; ++i)
            if (!(x[i] >= low && x[i] <= high)) return false;
        return true;
    }
};

}  // namespace parallax::sim
