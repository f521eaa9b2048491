#include "parallax/rl/concepts.hpp"

#include "parallax/rl/box.hpp"
#include "parallax/rl/pendulum.hpp"

#include <doctest/doctest.h>

using namespace parallax;

namespace {
struct NoSpaces {  // lacks observation_space / action_space
    static constexpr std::size_t observation_dim = 1, action_dim = 1;
    using Observation = std::array<float, 1>;
    using Action = std::array<float, 1>;
    struct R { Observation observation; float reward; bool terminated, truncated; };
    Observation reset(std::uint64_t) { return {}; }
    R step(const Action&) { return {}; }
};
struct WrongObservation {
    static constexpr std::size_t observation_dim = 2, action_dim = 1;
    static constexpr rl::Box<Shape<2>> observation_space{};
    static constexpr rl::Box<Shape<1>> action_space{};
    using Observation = std::array<float, 3>;  // does not match observation_dim
    using Action = std::array<float, 1>;
    struct R { Observation observation; float reward; bool terminated, truncated; };
    Observation reset(std::uint64_t) { return {}; }
    R step(const Action&) { return {}; }
};
}  // namespace

TEST_CASE("rl::Environment: accepts Pendulum, rejects environments without spaces or with mismatched sizes")
{
    static_assert(rl::Environment<rl::Pendulum>);
    static_assert(!rl::Environment<NoSpaces>);
    static_assert(!rl::Environment<WrongObservation>);
    CHECK(true);
}
