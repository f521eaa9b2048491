// parallax/rl/concepts.hpp: what PPO needs of an environment with a flat observation vector.
//
// reset(seed) -> Observation; step(action) -> {observation, reward, terminated, truncated}, and the
// spaces as static constexpr Boxes, so an agent checks sizes and bounds at compile time. Image
// environments (sim::NavEnv) reach PPO through a feature extractor that produces such vectors.
//   static_assert(parallax::rl::Environment<parallax::rl::Pendulum>);
#pragma once

#include <array>
#include <concepts>
#include <cstddef>
#include <cstdint>

namespace parallax::rl {

template <class E>
concept Environment = requires(E& e, std::uint64_t seed, const typename E::Action& action) {
    { E::observation_dim } -> std::convertible_to<std::size_t>;
    { E::action_dim } -> std::convertible_to<std::size_t>;
    E::observation_space.low;
    E::action_space.low;
    { e.reset(seed) } -> std::convertible_to<typename E::Observation>;
    e.step(action).observation;
    { e.step(action).reward } -> std::convertible_to<float>;
    { e.step(action).terminated } -> std::convertible_to<bool>;
    { e.step(action).truncated } -> std::convertible_to<bool>;
} && std::same_as<typename E::Observation, std::array<float, E::observation_dim>>
  && std::same_as<typename E::Action, std::array<float, E::action_dim>>;

}  // namespace parallax::rl
