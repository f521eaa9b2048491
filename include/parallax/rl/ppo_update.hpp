// parallax/rl/ppo_update.hpp: PPO's update, the one routine Ppo and NavPpo share (SB3's PPO.train, SPEC Decision 18).
//
// n_epochs passes over the rollout in shuffled minibatches: the clipped surrogate, the value loss
// and the entropy bonus (rl/ppo_loss.hpp) with per-minibatch advantage normalisation, backward
// through the separate policy and value MLPs, global gradient clipping and one AdamW step each. The
// feature stage is the only point where callers differ: `stage.forward(idx, n, x, ctx)` may rewrite
// the minibatch's observation rows before the MLPs see them (the end-to-end encoder re-encodes its
// images there), and `stage.backward(dx_pi, dx_vf, ctx)` receives d loss / d observation from both
// MLPs (where the encoder takes its gradient). IdentityFeatures does neither (Pendulum, detached
// extractors).
//   const auto s = parallax::rl::ppo_update(net, params, opt, buffer, cfg, shuffle_rng, batch_rng, pool, IdentityFeatures{});
#pragma once

#include "parallax/core/context.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/optim/adamw.hpp"
#include "parallax/optim/clip.hpp"
#include "parallax/rl/ppo_loss.hpp"
#include "parallax/rl/rollout_buffer.hpp"

#include <algorithm>
#include <array>
#include <cstddef>
#include <numeric>
#include <vector>

namespace parallax::rl {

// Means over the update's minibatches.
struct PpoUpdateStats {
    double policy_loss = 0, value_loss = 0, approx_kl = 0, clip_fraction = 0, grad_norm = 0;
    std::size_t minibatches = 0;
};

// Copies the update's means into an agent's statistics (PpoStats, NavStats: the same five fields).
template <class Stats>
void record_update(Stats& stats, const PpoUpdateStats& s) noexcept
{
    stats.policy_loss = s.policy_loss;
    stats.value_loss = s.value_loss;
    stats.approx_kl = s.approx_kl;
    stats.clip_fraction = s.clip_fraction;
    stats.grad_norm = s.grad_norm;
}

struct IdentityFeatures {
    template <class X>
    void forward(const std::size_t*, std::size_t, X&, Context&) {}
    template <class X>
    void backward(const X&, const X&, Context&) {}
};

// `shuffle`: the update's permutation stream; `batch_rng.split(k)` seeds minibatch k's Context.
template <class Net, std::size_t ObsDim, std::size_t ActDim, class Cfg, class Stage>
PpoUpdateStats ppo_update(Net& net, optim::ParamList<float>& params, optim::AdamW<float>& opt, const RolloutBuffer<ObsDim, ActDim>& buffer,
                          const Cfg& cfg, Rng shuffle, const Rng& batch_rng, ThreadPool* pool, Stage&& stage)
{
    const std::size_t n = buffer.size(), mb = std::min(cfg.batch_size, n);
    std::vector<std::size_t> order(n);
    std::iota(order.begin(), order.end(), std::size_t{0});
    Tensor<Shape<ObsDim>> x(mb), dx_pi, dx_vf;
    Tensor<Shape<ActDim>> mean, dmean(mb);
    Tensor<Shape<1>> value, dvalue(mb);
    typename Net::PolicyNet::Cache pi_cache;
    typename Net::ValueNet::Cache vf_cache;
    std::vector<float> actions(mb * ActDim), old_logp(mb), returns(mb);
    std::vector<double> adv(mb);
    PpoUpdateStats s;
    for (std::size_t epoch = 0; epoch < cfg.n_epochs; ++epoch) {
        shuffle.shuffle(order.begin(), order.end());
        for (std::size_t start = 0; start + mb <= n; start += mb) {
            Context ctx{Mode::train, pool, batch_rng.split(s.minibatches)};
            buffer.gather(order.data() + start, mb, x.data(), actions.data(), old_logp.data(), returns.data(), adv.data());
            stage.forward(order.data() + start, mb, x, ctx);
            if (cfg.normalize_advantage) normalize_advantages(adv);
            net.pi.forward(x, mean, pi_cache, ctx);
            net.vf.forward(x, value, vf_cache, ctx);
            const PpoMinibatch batch{mb, actions.data(), old_logp.data(), adv.data(), returns.data()};
            std::array<double, ActDim> dlog_std{};
            const PpoLossTerms terms = ppo_loss<ActDim>(batch, mean.data(), net.log_std.data(), value.data(),
                                                        {cfg.clip_range, cfg.vf_coef, cfg.ent_coef}, dmean.data(), dvalue.data(),
                                                        dlog_std.data());
            opt.zero_grad();
            net.pi.backward(x, mean, dmean, dx_pi, pi_cache, ctx);
            net.vf.backward(x, value, dvalue, dx_vf, vf_cache, ctx);
            for (std::size_t k = 0; k < ActDim; ++k) net.log_std.grad[k] += float(dlog_std[k]);
            stage.backward(dx_pi, dx_vf, ctx);
            s.grad_norm += optim::clip_grad_norm(params, cfg.max_grad_norm, pool);
            opt.step();
            s.policy_loss += terms.policy_loss;
            s.value_loss += terms.value_loss;
            s.approx_kl += terms.approx_kl;
            s.clip_fraction += terms.clip_fraction;
            ++s.minibatches;
        }
    }
    const double nb = double(std::max<std::size_t>(s.minibatches, 1));
    s.policy_loss /= nb, s.value_loss /= nb, s.approx_kl /= nb, s.clip_fraction /= nb, s.grad_norm /= nb;
    return s;
}

}  // namespace parallax::rl
