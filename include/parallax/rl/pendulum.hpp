// parallax/rl/pendulum.hpp: Gymnasium's Pendulum-v1, the known task PPO is checked on.
//
// Dynamics, reward and bounds exactly as Gymnasium documents them: theta'' = 3g/(2l) sin(theta) +
// 3/(m l^2) u with g = 10, m = l = 1, dt = 0.05, |theta'| <= 8, |u| <= 2; observation (cos, sin,
// theta'); reward -(angle^2 + 0.1 theta'^2 + 0.001 u^2); start theta ~ U(-pi, pi), theta' ~ U(-1, 1);
// truncated after 200 steps, never terminated. Good play scores about -150 per episode.
//   parallax::rl::Pendulum env; auto obs = env.reset(7);
//   auto r = env.step({0.5f});   // r.observation, r.reward, r.truncated
#pragma once

#include "parallax/core/random.hpp"
#include "parallax/core/shape.hpp"
#include "parallax/rl/box.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

namespace parallax::rl {

class Pendulum {
public:
    static constexpr std::size_t observation_dim = 3, action_dim = 1;
    using Observation = std::array<float, observation_dim>;
    using Action = std::array<float, action_dim>;
    static constexpr double max_speed = 8, max_torque = 2, dt = 0.05, g = 10, m = 1, l = 1;
    static constexpr std::size_t max_steps = 200;
    static constexpr Box<Shape<observation_dim>> observation_space{{-1.f, -1.f, -8.f}, {1.f, 1.f, 8.f}};
    static constexpr Box<Shape<action_dim>> action_space{{-2.f}, {2.f}};

    struct StepResult {
        Observation observation;
        float reward = 0;
        bool terminated = false;
        bool truncated = false;
    };

    Observation reset(std::uint64_t seed)
    {
        Rng rng(seed);
        theta_ = rng.uniform_double(-M_PI, M_PI);
        theta_dot_ = rng.uniform_double(-1.0, 1.0);
        steps_ = 0;
        return observe();
    }

    StepResult step(const Action& action)
    {
        const double u = std::clamp(double(action[0]), -max_torque, max_torque);
        const double angle = std::remainder(theta_, 2 * M_PI);  // normalised to [-pi, pi]
        const double cost = angle * angle + 0.1 * theta_dot_ * theta_dot_ + 0.001 * u * u;
        theta_dot_ = std::clamp(theta_dot_ + (3 * g / (2 * l) * std::sin(theta_) + 3.0 / (m * l * l) * u) * dt, -max_speed, max_speed);
        theta_ += theta_dot_ * dt;
        ++steps_;
        return {observe(), float(-cost), false, steps_ >= max_steps};
    }

    double theta() const noexcept { return theta_; }
    double theta_dot() const noexcept { return theta_dot_; }

private:
    Observation observe() const { return {float(std::cos(theta_)), float(std::sin(theta_)), float(theta_dot_)}; }

    double theta_ = 0, theta_dot_ = 0;
    std::size_t steps_ = 0;
};

}  // namespace parallax::rl
