// parallax/rl/ppo_loss.hpp: PPO's minibatch loss and its gradient (Schulman et al. 2017, Eq. 7 and 9; SB3's PPO.train).
//
// loss = -mean(min(r A, clip(r, 1 +- eps) A)) + vf_coef mean((V - R)^2) - ent_coef H, with r = exp(log pi(a) - log pi_old(a))
// for a diagonal Gaussian pi = N(mean, exp(log_std)) and H its entropy. Inputs are one minibatch of m samples:
// the policy means (m, ActDim), the shared log-std (ActDim), the values (m) and the buffer's actions,
// old log-probs, advantages (already normalised) and returns. Writes d loss / d mean, d value, d log_std.
//   auto terms = parallax::rl::ppo_loss<4>(batch, mean, log_std, value, cfg, dmean, dvalue, dlog_std);
//   pi.backward(x, mean_t, dmean_t, dx, cache, ctx);   // terms.policy_loss, terms.approx_kl
#pragma once

#include "parallax/config.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <vector>

namespace parallax::rl {

// log N(a; mean, exp(log_std)) summed over the action dimensions.
template <std::size_t ActDim, class T, class U>
double gaussian_log_prob(const U* a, const T* mean, const T* log_std) noexcept
{
    double s = 0;
    for (std::size_t i = 0; i < ActDim; ++i) {
        const double z = (double(a[i]) - double(mean[i])) * std::exp(-double(log_std[i]));
        s += -0.5 * z * z - double(log_std[i]) - 0.5 * std::log(2 * std::numbers::pi);
    }
    return s;
}

// Entropy of the diagonal Gaussian: sum(0.5 + 0.5 log(2 pi) + log_std).
template <std::size_t ActDim, class T>
double gaussian_entropy(const T* log_std) noexcept
{
    double s = 0;
    for (std::size_t i = 0; i < ActDim; ++i) s += 0.5 + 0.5 * std::log(2 * std::numbers::pi) + double(log_std[i]);
    return s;
}

// SB3 normalises per minibatch with (A - mean) / (std + 1e-8), std unbiased (torch), only when the
// minibatch holds more than one sample.
inline void normalize_advantages(std::vector<double>& adv)
{
    const std::size_t m = adv.size();
    if (m <= 1) return;
    double mean = 0, var = 0;
    for (double a : adv) mean += a / double(m);
    for (double a : adv) var += (a - mean) * (a - mean);
    const double sd = std::sqrt(var / double(m - 1));
    for (double& a : adv) a = (a - mean) / (sd + 1e-8);
}

// One minibatch of the rollout buffer, gathered into contiguous arrays.
struct PpoMinibatch {
    std::size_t size = 0;
    const float* actions = nullptr;        // (size, ActDim), the unclipped Gaussian samples
    const float* old_log_probs = nullptr;  // (size)
    const double* advantages = nullptr;    // (size), normalised when the config says so
    const float* returns = nullptr;        // (size), the value targets
};

struct PpoLossCoefficients {
    double clip_range = 0.2;
    double vf_coef = 0.5;
    double ent_coef = 0.0;
};

struct PpoLossTerms {
    double total = 0;
    double policy_loss = 0;   // the clipped surrogate, negated
    double value_loss = 0;    // mean squared error, before vf_coef
    double entropy = 0;
    double approx_kl = 0;     // SB3's mean((r - 1) - log r)
    double clip_fraction = 0;
};

// Loss of one minibatch; dmean (size, ActDim) and dvalue (size) are overwritten, dlog_std (ActDim)
// is overwritten with d loss / d log_std (the surrogate's and the entropy bonus's).
template <std::size_t ActDim, class T>
PpoLossTerms ppo_loss(const PpoMinibatch& mb, const T* mean, const T* log_std, const T* value, const PpoLossCoefficients& c,
                      T* dmean, T* dvalue, double* dlog_std)
{
    PARALLAX_ASSERT(mb.size > 0, "parallax::rl::ppo_loss: the minibatch is empty");
    const double m = double(mb.size);
    PpoLossTerms out;
    for (std::size_t k = 0; k < ActDim; ++k) dlog_std[k] = 0;
    for (std::size_t j = 0; j < mb.size; ++j) {
        const float* a = mb.actions + j * ActDim;
        const T* mu = mean + j * ActDim;
        const double adv = mb.advantages[j];
        const double logp = gaussian_log_prob<ActDim>(a, mu, log_std);
        const double log_ratio = logp - double(mb.old_log_probs[j]);
        const double ratio = std::exp(log_ratio);
        const double clipped = std::clamp(ratio, 1 - c.clip_range, 1 + c.clip_range);
        out.policy_loss += -std::min(ratio * adv, clipped * adv) / m;
        // d(-min(r A, clip(r) A)) / d logp = -r A where the unclipped term is the minimum or r is inside the clip range.
        const bool inside = ratio >= 1 - c.clip_range && ratio <= 1 + c.clip_range;
        const double dlogp = (inside || ratio * adv <= clipped * adv) ? -ratio * adv / m : 0.0;
        for (std::size_t k = 0; k < ActDim; ++k) {
            const double sigma = std::exp(double(log_std[k]));
            const double z = (double(a[k]) - double(mu[k])) / sigma;
            dmean[j * ActDim + k] = T(dlogp * z / sigma);
            dlog_std[k] += dlogp * (z * z - 1);
        }
        const double err = double(value[j]) - double(mb.returns[j]);
        out.value_loss += err * err / m;
        dvalue[j] = T(c.vf_coef * 2 * err / m);
        out.approx_kl += ((ratio - 1) - log_ratio) / m;
        out.clip_fraction += (std::abs(ratio - 1) > c.clip_range ? 1.0 : 0.0) / m;
    }
    out.entropy = gaussian_entropy<ActDim>(log_std);
    for (std::size_t k = 0; k < ActDim; ++k) dlog_std[k] -= c.ent_coef;  // H = sum(log_std) + const
    out.total = out.policy_loss + c.vf_coef * out.value_loss - c.ent_coef * out.entropy;
    return out;
}

}  // namespace parallax::rl
