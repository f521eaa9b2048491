// parallax/rl/ppo.hpp: proximal policy optimisation (Schulman et al. 2017) with SB3's semantics (SPEC §4.4, Decision 18).
//
// Collect n_steps from each of N environments with the Gaussian policy, bootstrap truncated
// episodes with V(final observation), compute GAE, then n_epochs passes of shuffled minibatches of
// the clipped surrogate, the value loss (vf_coef) and the entropy bonus (ent_coef), with
// per-minibatch advantage normalisation, global gradient clipping and AdamW. Actions are clipped
// to the action space before the environment sees them; the buffer keeps the unclipped samples.
// Deterministic evaluation acts with the mean. Everything random draws from one seeded stream.
// Optional, off by default as in SB3 without VecNormalize: observation normalisation and reward
// scaling by the running std of the discounted return (VecNormalize's norm_obs / norm_reward).
//   parallax::rl::Ppo<3, 1> ppo(config, seed);
//   ppo.learn(envs, 200'000, [](const auto& stats) { ... return true; });
#pragma once

#include "parallax/optim/adamw.hpp"
#include "parallax/rl/actor_critic.hpp"
#include "parallax/rl/concepts.hpp"
#include "parallax/rl/ppo_loss.hpp"
#include "parallax/rl/ppo_update.hpp"
#include "parallax/rl/rollout_buffer.hpp"
#include "parallax/rl/running_norm.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

namespace parallax::rl {

struct PpoConfig {
    std::size_t n_steps = 2048;      // per environment and rollout
    std::size_t batch_size = 64;     // minibatch
    std::size_t n_epochs = 10;
    double gamma = 0.99;
    double gae_lambda = 0.95;
    double clip_range = 0.2;
    double vf_coef = 0.5;
    double ent_coef = 0.0;
    double max_grad_norm = 0.5;
    double learning_rate = 3e-4;
    bool linear_lr_decay = false;    // SB3's linear schedule to 0 over the run
    double adam_eps = 1e-5;
    double weight_decay = 0.01;      // AdamW (the thesis swaps SB3's Adam for AdamW)
    double log_std_init = 0.0;
    bool normalize_advantage = true;
    bool normalize_observations = false;  // VecNormalize-style running statistics
    bool normalize_rewards = false;       // VecNormalize(norm_reward=True): rewards / std of the discounted return
    double reward_clip = 10.0;            // VecNormalize's clip_reward

    template <class V>
    void fields(V& v)
    {
        v("n_steps", n_steps);
        v("batch_size", batch_size);
        v("n_epochs", n_epochs);
        v("gamma", gamma);
        v("gae_lambda", gae_lambda);
        v("clip_range", clip_range);
        v("vf_coef", vf_coef);
        v("ent_coef", ent_coef);
        v("max_grad_norm", max_grad_norm);
        v("learning_rate", learning_rate);
        v("linear_lr_decay", linear_lr_decay);
        v("adam_eps", adam_eps);
        v("weight_decay", weight_decay);
        v("log_std_init", log_std_init);
        v("normalize_advantage", normalize_advantage);
        v("normalize_observations", normalize_observations);
        v("normalize_rewards", normalize_rewards);
        v("reward_clip", reward_clip);
    }
};

struct PpoStats {
    std::size_t steps = 0;              // environment steps so far (all environments)
    std::size_t updates = 0;            // rollouts so far
    double mean_episode_return = NAN;   // episodes that ended in the last rollout
    std::size_t episodes = 0;
    double policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0, grad_norm = 0;
};

template <std::size_t ObsDim, std::size_t ActDim, std::size_t Hidden = 64>
class Ppo {
public:
    static constexpr std::size_t observation_dim = ObsDim, action_dim = ActDim;
    using Net = ActorCritic<ObsDim, ActDim, Hidden, float>;
    using ObsShape = Shape<ObsDim>;

    Ppo(const PpoConfig& cfg, std::uint64_t seed, ThreadPool* pool = nullptr)
        : cfg_(cfg), rng_(seed), pool_(pool), params_(net_),
          opt_(params_, {.lr = cfg.learning_rate, .eps = cfg.adam_eps, .weight_decay = cfg.weight_decay}, {}, pool)
    {
        PARALLAX_ASSERT(cfg.batch_size > 0 && cfg.n_steps > 0 && cfg.n_epochs > 0, "parallax::rl::Ppo: n_steps, batch_size and n_epochs must be > 0");
        Rng init = rng_.split(0);
        net_.init(init, cfg.log_std_init);
    }

    Net& net() noexcept { return net_; }
    const PpoConfig& config() const noexcept { return cfg_; }
    RunningNorm<ObsDim>& observation_norm() noexcept { return norm_; }
    RunningNorm<1>& return_norm() noexcept { return return_norm_; }
    optim::AdamW<float>& optimizer() noexcept { return opt_; }
    const PpoStats& stats() const noexcept { return stats_; }
    const RolloutBuffer<ObsDim, ActDim>& buffer() const noexcept { return buffer_; }  // the last rollout

    // The deterministic action (the mean, clipped) for one raw observation.
    template <Environment E>
    typename E::Action act_deterministic(const typename E::Observation& obs)
    {
        static_assert(E::observation_dim == ObsDim && E::action_dim == ActDim,
                      "parallax::rl::Ppo: the agent's observation/action sizes must equal the environment's");
        Tensor<ObsShape> x(1);
        prepare(obs.data(), x.data(), 1, false);
        Tensor<Shape<ActDim>> mean;
        typename Net::PolicyNet::Cache cache;
        Context ctx{Mode::eval};
        net_.pi.forward(x, mean, cache, ctx);
        typename E::Action a;
        for (std::size_t i = 0; i < ActDim; ++i) a[i] = std::clamp(mean[i], E::action_space.low[i], E::action_space.high[i]);
        return a;
    }

    // Trains on `envs` (N copies of one environment type) for about `total_steps` environment steps
    // (whole rollouts). `on_update(stats)` runs after each update; returning false stops early.
    template <Environment E, class OnUpdate>
    void learn(std::vector<E>& envs, std::size_t total_steps, OnUpdate&& on_update)
    {
        static_assert(E::observation_dim == ObsDim && E::action_dim == ActDim,
                      "parallax::rl::Ppo: the agent's observation/action sizes must equal the environment's");
        const std::size_t n = envs.size();
        PARALLAX_ASSERT(n > 0, "parallax::rl::Ppo::learn: needs at least one environment");
        buffer_.resize(cfg_.n_steps, n);
        if (raw_.size() != n) {
            raw_.assign(n, {});
            episode_return_.assign(n, 0.0);
            episode_index_.assign(n, 0);
            for (std::size_t e = 0; e < n; ++e) raw_[e] = envs[e].reset(episode_seed(e, 0));
        }
        const std::size_t rollouts = std::max<std::size_t>(1, total_steps / (cfg_.n_steps * n));
        Tensor<ObsShape> x(n);
        Tensor<Shape<ActDim>> mean(n);
        Tensor<Shape<1>> value(n), final_value;
        typename Net::PolicyNet::Cache pi_cache;
        typename Net::ValueNet::Cache vf_cache;
        Context ctx{Mode::eval, pool_};
        std::vector<float> flat(n * ObsDim);  // the environments' raw observations, batched
        std::vector<float> raw_reward(n);
        // Time-limit truncations: the buffer index and the final observation, as the policy sees it.
        std::vector<std::size_t> truncated;
        std::vector<float> final_obs;
        for (std::size_t r = 0; r < rollouts; ++r) {
            if (cfg_.linear_lr_decay) opt_.set_lr(cfg_.learning_rate * (1.0 - double(r) / double(rollouts)));
            double finished_return = 0;
            std::size_t finished = 0;
            truncated.clear();
            final_obs.clear();
            for (std::size_t t = 0; t < cfg_.n_steps; ++t) {
                for (std::size_t e = 0; e < n; ++e) std::copy(raw_[e].begin(), raw_[e].end(), flat.begin() + e * ObsDim);
                prepare(flat.data(), x.data(), n, true);
                net_.pi.forward(x, mean, pi_cache, ctx);
                Rng step_rng = rng_.split(1).split(stats_.steps / n + t);
                for (std::size_t e = 0; e < n; ++e) {
                    const std::size_t i = t * n + e;
                    Rng noise = step_rng.split(e);
                    typename E::Action a;
                    float* stored = buffer_.actions.data() + i * ActDim;
                    for (std::size_t k = 0; k < ActDim; ++k) {
                        stored[k] = mean(e, k) + std::exp(net_.log_std.value[k]) * noise.normal();
                        a[k] = std::clamp(stored[k], E::action_space.low[k], E::action_space.high[k]);
                    }
                    std::copy_n(x.sample(e), ObsDim, buffer_.observations.data() + i * ObsDim);
                    buffer_.log_probs[i] = float(Net::log_prob(stored, mean.sample(e), net_.log_std.data()));
                    const auto res = envs[e].step(a);
                    raw_reward[e] = res.reward;
                    episode_return_[e] += res.reward;
                    buffer_.done[i] = res.terminated || res.truncated;
                    if (res.truncated && !res.terminated) {
                        final_obs.resize(final_obs.size() + ObsDim);
                        prepare(res.observation.data(), final_obs.data() + final_obs.size() - ObsDim, 1, false);
                        truncated.push_back(i);
                    }
                    if (buffer_.done[i]) {
                        finished_return += episode_return_[e];
                        ++finished;
                        episode_return_[e] = 0;
                        raw_[e] = envs[e].reset(episode_seed(e, ++episode_index_[e]));
                    } else {
                        raw_[e] = res.observation;
                    }
                }
                scale_rewards(raw_reward.data(), buffer_.done.data() + t * n, buffer_.rewards.data() + t * n, n);
            }
            // The value net does not change during the rollout, so V of every observation comes from
            // one batched forward afterwards: the same numbers as step by step, at a fraction of the
            // cost of n_steps small products.
            const std::size_t steps_here = cfg_.n_steps * n;
            auto all_x = Tensor<ObsShape>::view(buffer_.observations.data(), steps_here);
            auto all_values = Tensor<Shape<1>>::view(buffer_.values.data(), steps_here);
            net_.vf.forward(all_x, all_values, vf_cache, ctx);
            if (!truncated.empty()) {  // bootstrap the time limit with V(final observation), as SB3 does
                auto final_x = Tensor<ObsShape>::view(final_obs.data(), truncated.size());
                net_.vf.forward(final_x, final_value, vf_cache, ctx);
                for (std::size_t j = 0; j < truncated.size(); ++j)
                    buffer_.rewards[truncated[j]] = float(double(buffer_.rewards[truncated[j]]) + cfg_.gamma * final_value[j]);
            }
            // V of the observation after the last step, for the GAE bootstrap.
            for (std::size_t e = 0; e < n; ++e) std::copy(raw_[e].begin(), raw_[e].end(), flat.begin() + e * ObsDim);
            prepare(flat.data(), x.data(), n, false);
            net_.vf.forward(x, value, vf_cache, ctx);
            buffer_.compute_gae(value.data(), cfg_.gamma, cfg_.gae_lambda);
            stats_.steps += cfg_.n_steps * n;
            stats_.episodes = finished;
            stats_.mean_episode_return = finished ? finished_return / double(finished) : NAN;
            update();
            ++stats_.updates;
            if (!on_update(stats_)) return;
        }
    }

    // PPO epochs over the current buffer (rl/ppo_update.hpp); the observations are the features.
    void update()
    {
        const PpoUpdateStats s = ppo_update(net_, params_, opt_, buffer_, cfg_, rng_.split(2).split(stats_.updates),
                                            rng_.split(5).split(stats_.updates), pool_, IdentityFeatures{});
        record_update(stats_, s);
        stats_.entropy = net_.entropy();
    }

    // Mean return of `episodes` deterministic episodes on copies of `env`, seeds seed.split(k). The
    // episodes run side by side, so the policy sees one batch per step rather than one observation.
    template <Environment E>
    double evaluate(const E& env, std::size_t episodes, std::uint64_t seed)
    {
        static_assert(E::observation_dim == ObsDim && E::action_dim == ActDim,
                      "parallax::rl::Ppo: the agent's observation/action sizes must equal the environment's");
        if (episodes == 0) return NAN;
        Rng root(seed);
        std::vector<E> envs(episodes, env);
        std::vector<std::size_t> live(episodes);  // episodes still running, in order
        std::iota(live.begin(), live.end(), std::size_t{0});
        std::vector<float> flat(episodes * ObsDim);
        for (std::size_t k = 0; k < episodes; ++k) {
            const auto obs = envs[k].reset(root.split(k).next_u64());
            std::copy(obs.begin(), obs.end(), flat.begin() + k * ObsDim);
        }
        std::vector<double> returns(episodes, 0.0);
        Tensor<ObsShape> x;
        Tensor<Shape<ActDim>> mean;
        typename Net::PolicyNet::Cache cache;
        Context ctx{Mode::eval, pool_};
        while (!live.empty()) {
            x.resize(live.size());
            prepare(flat.data(), x.data(), live.size(), false);
            net_.pi.forward(x, mean, cache, ctx);
            std::size_t kept = 0;
            for (std::size_t j = 0; j < live.size(); ++j) {
                typename E::Action a;
                for (std::size_t i = 0; i < ActDim; ++i) a[i] = std::clamp(mean(j, i), E::action_space.low[i], E::action_space.high[i]);
                const auto res = envs[live[j]].step(a);
                returns[live[j]] += res.reward;
                if (res.terminated || res.truncated) continue;
                std::copy(res.observation.begin(), res.observation.end(), flat.begin() + kept * ObsDim);
                live[kept++] = live[j];
            }
            live.resize(kept);
        }
        // Summed in episode order, so the mean does not depend on which episodes ended first.
        double total = 0;
        for (double r : returns) total += r;
        return total / double(episodes);
    }

private:
    std::uint64_t episode_seed(std::size_t env, std::uint64_t episode) const
    {
        Rng r = rng_.split(3).split(env).split(episode);
        return r.next_u64();
    }

    // Observation normalisation: statistics updated on collection batches only.
    void prepare(const float* raw, float* out, std::size_t n, bool update_stats)
    {
        if (!cfg_.normalize_observations) {
            std::copy_n(raw, n * ObsDim, out);
            return;
        }
        if (update_stats) norm_.update(raw, n);
        norm_.normalize(raw, out, n);
    }

    // VecNormalize's reward scaling: divide by the running standard deviation of the discounted
    // return (not centred, so the sign of a reward survives), clip to +-reward_clip; the return
    // restarts where an episode ended.
    void scale_rewards(const float* raw, const unsigned char* done, float* out, std::size_t n)
    {
        if (!cfg_.normalize_rewards) {
            std::copy_n(raw, n, out);
            return;
        }
        discounted_.resize(n, 0.f);
        for (std::size_t e = 0; e < n; ++e) discounted_[e] = float(cfg_.gamma * discounted_[e] + raw[e]);
        return_norm_.update(discounted_.data(), n);
        const double inv = 1.0 / std::sqrt(return_norm_.var[0] + 1e-8);
        for (std::size_t e = 0; e < n; ++e) {
            out[e] = float(std::clamp(double(raw[e]) * inv, -cfg_.reward_clip, cfg_.reward_clip));
            if (done[e]) discounted_[e] = 0.f;
        }
    }

    PpoConfig cfg_;
    Rng rng_;
    ThreadPool* pool_;
    Net net_;
    optim::ParamList<float> params_;
    optim::AdamW<float> opt_;
    RolloutBuffer<ObsDim, ActDim> buffer_;
    RunningNorm<ObsDim> norm_;
    RunningNorm<1> return_norm_;         // of the discounted return, for normalize_rewards
    std::vector<float> discounted_;      // each environment's discounted return so far
    PpoStats stats_;
    std::vector<std::array<float, ObsDim>> raw_;  // each environment's current observation
    std::vector<double> episode_return_;
    std::vector<std::uint64_t> episode_index_;
};

}  // namespace parallax::rl
