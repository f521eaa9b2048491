// parallax/rl/rollout_buffer.hpp: on-policy rollouts of N environments and their GAE advantages.
//
// Sized at run time (steps x envs), row-major by step then environment, so a gradient all-reduce
// or a rollout gather can treat it as plain arrays. `done[t, e]` marks that episode e ended at step
// t (terminated or truncated); a truncated step's reward already carries gamma * V(final
// observation), as SB3 does, so GAE (Schulman et al. 2016, Eq. 16) may cut every done alike.
//   RolloutBuffer<3, 1> buf(2048, 4); ... buf.compute_gae(last_values, 0.99, 0.95);
#pragma once

#include "parallax/config.hpp"

#include <algorithm>
#include <cstddef>
#include <vector>

namespace parallax::rl {

template <std::size_t ObsDim, std::size_t ActDim>
struct RolloutBuffer {
    static constexpr std::size_t observation_dim = ObsDim, action_dim = ActDim;
    std::size_t steps = 0, envs = 0;
    std::vector<float> observations;  // (steps, envs, ObsDim), as the policy saw them (normalised)
    std::vector<float> actions;       // (steps, envs, ActDim), the Gaussian samples before clipping
    std::vector<float> log_probs;     // (steps, envs)
    std::vector<float> values;        // (steps, envs)
    std::vector<float> rewards;       // (steps, envs)
    std::vector<unsigned char> done;  // (steps, envs)
    std::vector<float> advantages;    // (steps, envs)
    std::vector<float> returns;       // (steps, envs) advantages + values: the value target

    RolloutBuffer() = default;
    RolloutBuffer(std::size_t n_steps, std::size_t n_envs) { resize(n_steps, n_envs); }

    void resize(std::size_t n_steps, std::size_t n_envs)
    {
        PARALLAX_ASSERT(n_steps > 0 && n_envs > 0, "parallax::rl::RolloutBuffer: needs at least one step and one environment");
        steps = n_steps;
        envs = n_envs;
        const std::size_t n = steps * envs;
        observations.assign(n * ObsDim, 0.f);
        actions.assign(n * ActDim, 0.f);
        log_probs.assign(n, 0.f);
        values.assign(n, 0.f);
        rewards.assign(n, 0.f);
        done.assign(n, 0);
        advantages.assign(n, 0.f);
        returns.assign(n, 0.f);
    }
    std::size_t size() const noexcept { return steps * envs; }

    // The transitions idx[0 .. n) as one minibatch: observation rows into obs (n x ObsDim), actions into
    // act (n x ActDim), and the per-step values PPO's loss reads.
    void gather(const std::size_t* idx, std::size_t n, float* obs, float* act, float* log_prob, float* ret, double* adv) const
    {
        for (std::size_t j = 0; j < n; ++j) {
            const std::size_t i = idx[j];
            std::copy_n(observations.data() + i * ObsDim, ObsDim, obs + j * ObsDim);
            std::copy_n(actions.data() + i * ActDim, ActDim, act + j * ActDim);
            log_prob[j] = log_probs[i];
            ret[j] = returns[i];
            adv[j] = advantages[i];
        }
    }

    // `last_values[e]`: V of each environment's observation after the last step (ignored where done).
    void compute_gae(const float* last_values, double gamma, double lambda)
    {
        std::vector<double> gae(envs, 0.0);
        for (std::size_t t = steps; t-- > 0;)
            for (std::size_t e = 0; e < envs; ++e) {
                const std::size_t i = t * envs + e;
                const double next_value = t + 1 < steps ? values[i + envs] : last_values[e];
                const double live = done[i] ? 0.0 : 1.0;
                const double delta = rewards[i] + gamma * next_value * live - values[i];
                gae[e] = delta + gamma * lambda * live * gae[e];
                advantages[i] = float(gae[e]);
                returns[i] = float(gae[e] + values[i]);
            }
    }
};

}  // namespace parallax::rl
