// parallax/rl/nav_ppo.hpp: PPO for vision-based navigation on [image features, nav vector] (SPEC §4, Decisions 15-20).
//
// N NavEnvs are stepped in parallel; each step the extractor encodes the left images, the Gaussian
// policy and the value MLP (ActorCritic<feature_size + nav_dim, 4>) act on [features, nav / bounds],
// and an auxiliary extractor takes its AdamW steps on the frames (rl/aux_trainer.hpp). Buffer choice:
// auxiliary extractors are detached, so the buffer stores the features computed at collection time
// (what the policy saw; memory n_steps * n_envs * feature_size floats). The end-to-end encoder is
// trained by the PPO loss, so its buffer stores the images (RGB8) and re-encodes each minibatch.
//   parallax::rl::NavPpo<IndoorNavEnv, Extractor> agent(cfg, env_params, seed, total_steps, &pool);
//   agent.rollout(on_step); agent.update();   auto eps = agent.evaluate(10, eval_seed);
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/optim/adamw.hpp"
#include "parallax/optim/clip.hpp"
#include "parallax/rl/actor_critic.hpp"
#include "parallax/rl/aux_trainer.hpp"
#include "parallax/rl/ppo.hpp"
#include "parallax/rl/ppo_loss.hpp"
#include "parallax/rl/rollout_buffer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace parallax::rl {

struct NavPpoConfig {
    PpoConfig ppo;               // Decision 18 (SB3 defaults, AdamW)
    std::size_t n_envs = 1;
    AuxTrainerConfig aux;        // Decision 19
    bool scale_nav = true;       // nav / observation bounds (Decision 15), so every input is O(1)

    template <class V>
    void fields(V& v)
    {
        v("ppo", ppo);
        v("n_envs", n_envs);
        v("aux", aux);
        v("scale_nav", scale_nav);
    }
};

// One finished episode: what Tables IV, V, VIII and IX average, and the path for Fig. 8.
struct NavEpisode {
    double episode_return = 0;
    double progress = 0;
    bool success = false;
    bool collision = false;
    std::size_t steps = 0;
    std::vector<std::array<float, 3>> path;  // positions (world, m), evaluation only
};

struct NavStats {
    std::uint64_t steps = 0, updates = 0;
    std::size_t episodes = 0;  // finished in the last rollout
    double mean_return = NAN, mean_progress = NAN, success_rate = NAN;
    double aux_loss = NAN;     // mean auxiliary loss over the last rollout
    double policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0, grad_norm = 0;
};

// Masked evaluation (Tables IV and VIII): the image features, or one navigation feature, replaced by
// uniform random values within the observation bounds.
struct NavMask {
    enum class Kind { none, image, nav } kind = Kind::none;
    std::size_t index = 0;  // nav feature for Kind::nav
};

template <class Env, class Extractor>
class NavPpo {
public:
    static constexpr std::size_t feature_size = Extractor::feature_size, nav_dim = Env::nav_dim;
    static constexpr std::size_t observation_dim = feature_size + nav_dim, action_dim = Env::action_dim;
    static constexpr bool end_to_end = Extractor::trained_by_rl;
    using image_shape = typename Env::image_shape;
    using Net = ActorCritic<observation_dim, action_dim, 64, float>;
    using ObsShape = Shape<observation_dim>;
    using Action = typename Env::Action;
    static constexpr std::size_t image_bytes = image_shape::size;
    static_assert(std::is_same_v<image_shape, typename Extractor::image_shape>,
                  "parallax::rl::NavPpo: the extractor's image shape must equal the environment's camera image");
    static_assert(action_dim == 4, "parallax::rl::NavPpo: the navigation action is (vx, vy, vz, w_z)");

    NavPpo(const NavPpoConfig& cfg, const typename Env::Params& env_params, std::uint64_t seed, std::uint64_t total_steps,
           ThreadPool* pool = nullptr)
        : cfg_(cfg), env_params_(env_params), seed_(seed), rng_(seed), pool_(pool)
    {
        PARALLAX_ASSERT(cfg.n_envs > 0 && cfg.ppo.n_steps > 0 && cfg.ppo.batch_size > 0 && cfg.ppo.n_epochs > 0,
                        "parallax::rl::NavPpo: n_envs, n_steps, batch_size and n_epochs must be > 0");
        Rng init_net = rng_.split(0).split(0), init_fx = rng_.split(0).split(1);
        net_.init(init_net, cfg.ppo.log_std_init);
        fx_.init(init_fx);
        params_.add(net_, "policy");
        if constexpr (end_to_end) params_.add(fx_, "extractor");
        opt_.emplace(params_, optim::AdamWOptions{.lr = cfg.ppo.learning_rate, .eps = cfg.ppo.adam_eps, .weight_decay = cfg.ppo.weight_decay},
                     std::vector<optim::ParamGroup>{}, pool);
        if constexpr (!end_to_end) aux_.emplace(fx_, cfg.aux, std::max<std::uint64_t>(1, total_steps / cfg.aux.every), rng_.split(4).key(), pool);
        const std::size_t n = cfg.n_envs;
        envs_.reserve(n);
        for (std::size_t e = 0; e < n; ++e) envs_.emplace_back(env_params_);
        episode_.assign(n, 0);
        episode_return_.assign(n, 0.0);
        actions_log_.assign(n, {});
        buffer_.resize(cfg.ppo.n_steps, n);
        if constexpr (end_to_end) images_.assign(buffer_.size() * image_bytes, 0);
        feature_range_[0].assign(feature_size, std::numeric_limits<float>::infinity());
        feature_range_[1].assign(feature_size, -std::numeric_limits<float>::infinity());
        for (std::size_t e = 0; e < n; ++e) envs_[e].reset(episode_rng(e, 0));
    }

    const NavPpoConfig& config() const noexcept { return cfg_; }
    Net& net() noexcept { return net_; }
    Extractor& extractor() noexcept { return fx_; }
    const NavStats& stats() const noexcept { return stats_; }
    std::uint64_t steps() const noexcept { return counters_[0]; }
    std::size_t steps_per_rollout() const noexcept { return cfg_.ppo.n_steps * cfg_.n_envs; }
    Env& env(std::size_t i) { return envs_[i]; }

    // One rollout of n_steps vector steps; on_step(steps so far) after each (for progress bars).
    template <class OnStep>
    void rollout(OnStep&& on_step)
    {
        const std::size_t n = envs_.size();
        Context eval{Mode::eval, pool_};
        std::vector<NavEpisode> finished;
        std::vector<std::size_t> truncated;
        std::vector<float> final_values(n, 0.f);
        for (std::size_t t = 0; t < cfg_.ppo.n_steps; ++t) {
            observe(eval);  // x_ (n, ObsDim), images_now_
            net_.pi.forward(x_, mean_, pi_cache_, eval);
            net_.vf.forward(x_, value_, vf_cache_, eval);
            Rng step_rng = rng_.split(1).split(counters_[0] / n);
            std::vector<Action> act(n);
            for (std::size_t e = 0; e < n; ++e) {
                const std::size_t i = t * n + e;
                Rng noise = step_rng.split(e);
                float* stored = buffer_.actions.data() + i * action_dim;
                for (std::size_t k = 0; k < action_dim; ++k) {
                    stored[k] = mean_(e, k) + std::exp(net_.log_std.value[k]) * noise.normal();
                    act[e][k] = std::clamp(stored[k], Env::action_space.low[k], Env::action_space.high[k]);
                }
                std::copy_n(x_.sample(e), observation_dim, buffer_.observations.data() + i * observation_dim);
                if constexpr (end_to_end) std::copy_n(envs_[e].left_frame().rgb.data(), image_bytes, images_.data() + i * image_bytes);
                buffer_.log_probs[i] = float(gaussian_log_prob<action_dim>(stored, mean_.sample(e), net_.log_std.data()));
                buffer_.values[i] = value_[e];
                if constexpr (!end_to_end) {
                    const auto& l = envs_[e].left_frame();
                    const bool right = env_params_.render_right;
                    aux_->add(l.rgb.data(), right ? envs_[e].right_frame().rgb.data() : nullptr, l.depth.data());
                    aux_->step();
                }
            }
            parallel_for(pool_, n, [&](std::size_t b, std::size_t end) {
                for (std::size_t e = b; e < end; ++e) envs_[e].step(act[e]);
            });
            truncated.clear();
            for (std::size_t e = 0; e < n; ++e) {
                const auto& r = envs_[e].last();
                actions_log_[e].insert(actions_log_[e].end(), act[e].begin(), act[e].end());
                episode_return_[e] += r.reward;
                buffer_.rewards[t * n + e] = r.reward;
                buffer_.done[t * n + e] = r.terminated || r.truncated;
                if (r.truncated && !r.terminated) truncated.push_back(e);
            }
            if (!truncated.empty()) {  // bootstrap the time limit with V(final observation), as SB3
                bootstrap_values(truncated, final_values, eval);
                for (std::size_t e : truncated) buffer_.rewards[t * n + e] += float(cfg_.ppo.gamma * final_values[e]);
            }
            for (std::size_t e = 0; e < n; ++e) {
                const auto& r = envs_[e].last();
                if (!(r.terminated || r.truncated)) continue;
                NavEpisode ep;
                ep.episode_return = episode_return_[e];
                ep.progress = r.info.progress;
                ep.success = r.info.success;
                ep.collision = r.info.collision;
                ep.steps = r.info.steps;
                finished.push_back(std::move(ep));
                episode_return_[e] = 0;
                actions_log_[e].clear();
                envs_[e].reset(episode_rng(e, ++episode_[e]));
            }
            counters_[0] += n;
            on_step(counters_[0]);
        }
        observe(eval);
        net_.vf.forward(x_, value_, vf_cache_, eval);
        buffer_.compute_gae(value_.data(), cfg_.ppo.gamma, cfg_.ppo.gae_lambda);
        stats_.steps = counters_[0];
        stats_.episodes = finished.size();
        stats_.mean_return = stats_.mean_progress = stats_.success_rate = NAN;
        if (!finished.empty()) {
            double r = 0, p = 0, s = 0;
            for (const auto& ep : finished) r += ep.episode_return, p += ep.progress, s += ep.success ? 1 : 0;
            const double m = double(finished.size());
            stats_.mean_return = r / m, stats_.mean_progress = p / m, stats_.success_rate = s / m;
        }
        if constexpr (!end_to_end) stats_.aux_loss = aux_->take_mean_loss();
        last_finished_ = std::move(finished);
    }
    // Episodes that ended during the last rollout.
    const std::vector<NavEpisode>& finished_episodes() const noexcept { return last_finished_; }

    // PPO epochs over the rollout just collected.
    void update()
    {
        const std::size_t n = buffer_.size(), mb = std::min(cfg_.ppo.batch_size, n);
        if (cfg_.ppo.linear_lr_decay) opt_->set_lr(cfg_.ppo.learning_rate * std::max(0.0, 1.0 - double(counters_[0]) / double(lr_horizon_)));
        std::vector<std::size_t> order(n);
        std::iota(order.begin(), order.end(), std::size_t{0});
        Tensor<ObsShape> x(mb), dx_pi, dx_vf;
        Tensor<Shape<action_dim>> mean, dmean(mb);
        Tensor<Shape<1>> value, dvalue(mb);
        Tensor<image_shape> mb_images(end_to_end ? mb : 0);
        std::vector<float> feats(end_to_end ? mb * feature_size : 0), dfeats(feats.size());
        std::vector<float> actions(mb * action_dim), old_logp(mb), returns(mb);
        std::vector<double> adv(mb);
        double pg_sum = 0, v_sum = 0, kl_sum = 0, clip_sum = 0, norm_sum = 0;
        std::size_t batches = 0;
        Rng shuffle = rng_.split(2).split(counters_[1]);
        for (std::size_t epoch = 0; epoch < cfg_.ppo.n_epochs; ++epoch) {
            shuffle.shuffle(order.begin(), order.end());
            for (std::size_t start = 0; start + mb <= n; start += mb) {
                Context ctx{Mode::train, pool_, rng_.split(5).split(counters_[1]).split(batches)};
                buffer_.gather(order.data() + start, mb, x.data(), actions.data(), old_logp.data(), returns.data(), adv.data());
                if constexpr (end_to_end) {
                    constexpr float scale = 1.f / 255.f;
                    for (std::size_t j = 0; j < mb; ++j) {
                        const std::uint8_t* img = images_.data() + order[start + j] * image_bytes;
                        for (std::size_t k = 0; k < image_bytes; ++k) mb_images.sample(j)[k] = float(img[k]) * scale;
                    }
                    fx_.forward(mb_images, feats.data(), ctx);
                    for (std::size_t j = 0; j < mb; ++j) std::copy_n(feats.data() + j * feature_size, feature_size, x.sample(j));
                }
                if (cfg_.ppo.normalize_advantage) normalize_advantages(adv);
                net_.pi.forward(x, mean, pi_cache_, ctx);
                net_.vf.forward(x, value, vf_cache_, ctx);
                const PpoMinibatch batch{mb, actions.data(), old_logp.data(), adv.data(), returns.data()};
                std::array<double, action_dim> dlog_std{};
                const PpoLossTerms terms = ppo_loss<action_dim>(batch, mean.data(), net_.log_std.data(), value.data(),
                                                                {cfg_.ppo.clip_range, cfg_.ppo.vf_coef, cfg_.ppo.ent_coef},
                                                                dmean.data(), dvalue.data(), dlog_std.data());
                opt_->zero_grad();
                net_.pi.backward(x, mean, dmean, dx_pi, pi_cache_, ctx);
                net_.vf.backward(x, value, dvalue, dx_vf, vf_cache_, ctx);
                for (std::size_t k = 0; k < action_dim; ++k) net_.log_std.grad[k] += float(dlog_std[k]);
                if constexpr (end_to_end) {  // the policy's and the value's gradients meet in the shared encoder (SB3)
                    for (std::size_t j = 0; j < mb; ++j)
                        for (std::size_t k = 0; k < feature_size; ++k)
                            dfeats[j * feature_size + k] = dx_pi(j, k) + dx_vf(j, k);
                    fx_.backward(mb_images, dfeats.data(), ctx);
                }
                norm_sum += optim::clip_grad_norm(params_, cfg_.ppo.max_grad_norm, pool_);
                opt_->step();
                pg_sum += terms.policy_loss;
                v_sum += terms.value_loss;
                kl_sum += terms.approx_kl;
                clip_sum += terms.clip_fraction;
                ++batches;
            }
        }
        ++counters_[1];
        stats_.updates = counters_[1];
        const double nb = double(std::max<std::size_t>(batches, 1));
        stats_.policy_loss = pg_sum / nb;
        stats_.value_loss = v_sum / nb;
        stats_.approx_kl = kl_sum / nb;
        stats_.clip_fraction = clip_sum / nb;
        stats_.grad_norm = norm_sum / nb;
        stats_.entropy = net_.entropy();
    }

    // For SB3's linear learning-rate decay: the run's length in environment steps.
    void set_lr_horizon(std::uint64_t total_steps) noexcept { lr_horizon_ = std::max<std::uint64_t>(1, total_steps); }

    // `episodes` deterministic episodes on fixed evaluation maps (map k from Rng(eval_seed).split(k),
    // the evaluation Poisson radius), all in lockstep so the extractor sees batches.
    std::vector<NavEpisode> evaluate(std::size_t episodes, std::uint64_t eval_seed, const NavMask& mask = {}, bool record_paths = false)
    {
        typename Env::Params p = env_params_;
        p.evaluation = true;
        p.render_right = false;
        std::vector<Env> envs;
        envs.reserve(episodes);
        for (std::size_t k = 0; k < episodes; ++k) envs.emplace_back(p);
        const Rng root(eval_seed);
        for (std::size_t k = 0; k < episodes; ++k) envs[k].reset(root.split(k));
        std::vector<NavEpisode> out(episodes);
        std::vector<std::size_t> active(episodes);
        std::iota(active.begin(), active.end(), std::size_t{0});
        if (record_paths)
            for (std::size_t k = 0; k < episodes; ++k) out[k].path.push_back(position(envs[k]));
        Context eval{Mode::eval, pool_};
        Tensor<image_shape> images;
        std::vector<float> feats;
        Tensor<ObsShape> x;
        Tensor<Shape<action_dim>> mean;
        typename Net::PolicyNet::Cache cache;
        Rng mask_rng = root.split(1u << 20);
        std::uint64_t t = 0;
        while (!active.empty()) {
            const std::size_t m = active.size();
            images.resize(m);
            for (std::size_t j = 0; j < m; ++j) std::copy_n(envs[active[j]].observation().image.data(), image_shape::size, images.sample(j));
            feats.resize(m * feature_size);
            encode(images, feats.data(), eval);
            x.resize(m);
            for (std::size_t j = 0; j < m; ++j) {
                Rng r = mask_rng.split(t).split(active[j]);
                if (mask.kind == NavMask::Kind::image)
                    for (std::size_t k = 0; k < feature_size; ++k) feats[j * feature_size + k] = masked_feature(k, r);
                std::array<float, nav_dim> nav = envs[active[j]].observation().nav;
                if (mask.kind == NavMask::Kind::nav) {
                    PARALLAX_ASSERT(mask.index < nav_dim, "parallax::rl::NavPpo::evaluate: the masked nav feature index is out of range");
                    nav[mask.index] = r.uniform(Env::nav_space.low[mask.index], Env::nav_space.high[mask.index]);
                }
                assemble(feats.data() + j * feature_size, nav.data(), x.sample(j));
            }
            net_.pi.forward(x, mean, cache, eval);
            parallel_for(pool_, m, [&](std::size_t b, std::size_t e) {
                for (std::size_t j = b; j < e; ++j) {
                    Action a;
                    for (std::size_t k = 0; k < action_dim; ++k) a[k] = std::clamp(mean(j, k), Env::action_space.low[k], Env::action_space.high[k]);
                    envs[active[j]].step(a);
                }
            });
            std::vector<std::size_t> still;
            for (std::size_t k : active) {
                const auto& r = envs[k].last();
                out[k].episode_return += r.reward;
                if (record_paths) out[k].path.push_back(position(envs[k]));
                if (r.terminated || r.truncated) {
                    out[k].progress = r.info.progress;
                    out[k].success = r.info.success;
                    out[k].collision = r.info.collision;
                    out[k].steps = r.info.steps;
                } else {
                    still.push_back(k);
                }
            }
            active.swap(still);
            ++t;
        }
        return out;
    }

    // Checkpoint support. Model: the policy and value MLPs, log-std and the extractor (+ BatchNorm stats).
    template <class F>
    void visit_parameters(F&& f)
    {
        net_.visit_parameters(prefixed("policy", f));
        fx_.visit_parameters(prefixed("extractor", f));
    }
    template <class F>
    void visit_buffers(F&& f)
    {
        fx_.visit_buffers(prefixed("extractor", f));
    }
    // Fixed-size state: both optimizers, counters, per-env episode indices and returns, feature ranges.
    template <class F>
    void visit_state(F&& f)
    {
        opt_->visit_state([&](std::string_view name, auto s) { f(std::string_view("ppo_optimizer." + std::string(name)), s); });
        if constexpr (!end_to_end)
            aux_->visit_state([&](std::string_view name, auto s) { f(std::string_view("aux." + std::string(name)), s); });
        f(std::string_view("counters"), std::span<std::uint64_t>(counters_));
        f(std::string_view("episode_index"), std::span<std::uint64_t>(episode_));
        f(std::string_view("episode_return"), std::span<double>(episode_return_));
        f(std::string_view("feature_min"), std::span<float>(feature_range_[0]));
        f(std::string_view("feature_max"), std::span<float>(feature_range_[1]));
    }
    // Variable-size state: each environment's actions since its episode began. With the episode
    // index it rebuilds the environment exactly (NavEnv is a pure function of seed and actions).
    void save_blobs(std::map<std::string, std::vector<std::byte>, std::less<>>& blobs) const
    {
        for (std::size_t e = 0; e < envs_.size(); ++e) {
            auto& b = blobs["env." + std::to_string(e) + ".actions"];
            b.resize(actions_log_[e].size() * sizeof(float));
            if (!b.empty()) std::memcpy(b.data(), actions_log_[e].data(), b.size());
        }
    }
    // After the model and visit_state were loaded: replays every environment to where it was.
    void load_blobs(const std::map<std::string, std::vector<std::byte>, std::less<>>& blobs)
    {
        for (std::size_t e = 0; e < envs_.size(); ++e) {
            const auto it = blobs.find("env." + std::to_string(e) + ".actions");
            PARALLAX_ASSERT(it != blobs.end() && it->second.size() % (action_dim * sizeof(float)) == 0,
                            "parallax::rl::NavPpo::load_blobs: an environment's action log is missing or damaged");
            actions_log_[e].resize(it->second.size() / sizeof(float));
            if (!it->second.empty()) std::memcpy(actions_log_[e].data(), it->second.data(), it->second.size());
        }
        parallel_for(pool_, envs_.size(), [&](std::size_t b, std::size_t end) {
            for (std::size_t e = b; e < end; ++e) {
                envs_[e].reset(episode_rng(e, episode_[e]));
                const auto& log = actions_log_[e];
                for (std::size_t k = 0; k < log.size(); k += action_dim) {
                    Action a;
                    std::copy_n(log.data() + k, action_dim, a.begin());
                    PARALLAX_ASSERT(!envs_[e].done(), "parallax::rl::NavPpo::load_blobs: a replayed episode ended early (different environment parameters?)");
                    envs_[e].step(a);
                }
            }
        });
        stats_.steps = counters_[0];
        stats_.updates = counters_[1];
    }

private:
    Rng episode_rng(std::size_t env, std::uint64_t episode) const { return rng_.split(3).split(env).split(episode); }

    static std::array<float, 3> position(const Env& env)
    {
        const auto& p = env.state().position;
        return {float(p.x()), float(p.y()), float(p.z())};
    }

    void encode(const Tensor<image_shape>& images, float* feats, Context& ctx)
    {
        if constexpr (end_to_end) {
            Context eval{Mode::eval, ctx.pool};
            fx_.forward(images, feats, eval);
        } else {
            fx_.features(images, feats, ctx);
        }
    }

    void assemble(const float* feats, const float* nav, float* x) const
    {
        std::copy_n(feats, feature_size, x);
        for (std::size_t k = 0; k < nav_dim; ++k)
            x[feature_size + k] = cfg_.scale_nav ? nav[k] / Env::nav_space.high[k] : nav[k];
    }

    float masked_feature(std::size_t k, Rng& r) const
    {
        const float lo = feature_range_[0][k], hi = feature_range_[1][k];
        return lo <= hi ? r.uniform(lo, hi) : 0.f;  // never observed: 0
    }

    // x_ from every environment's current observation; also tracks the features' observed range.
    void observe(Context& ctx)
    {
        const std::size_t n = envs_.size();
        images_now_.resize(n);
        for (std::size_t e = 0; e < n; ++e) std::copy_n(envs_[e].observation().image.data(), image_shape::size, images_now_.sample(e));
        feats_.resize(n * feature_size);
        encode(images_now_, feats_.data(), ctx);
        x_.resize(n);
        for (std::size_t e = 0; e < n; ++e) {
            const float* f = feats_.data() + e * feature_size;
            for (std::size_t k = 0; k < feature_size; ++k) {
                feature_range_[0][k] = std::min(feature_range_[0][k], f[k]);
                feature_range_[1][k] = std::max(feature_range_[1][k], f[k]);
            }
            assemble(f, envs_[e].observation().nav.data(), x_.sample(e));
        }
    }

    void bootstrap_values(const std::vector<std::size_t>& which, std::vector<float>& values, Context& ctx)
    {
        Tensor<image_shape> images(which.size());
        for (std::size_t j = 0; j < which.size(); ++j)
            std::copy_n(envs_[which[j]].observation().image.data(), image_shape::size, images.sample(j));
        std::vector<float> feats(which.size() * feature_size);
        encode(images, feats.data(), ctx);
        Tensor<ObsShape> x(which.size());
        for (std::size_t j = 0; j < which.size(); ++j)
            assemble(feats.data() + j * feature_size, envs_[which[j]].observation().nav.data(), x.sample(j));
        Tensor<Shape<1>> v;
        typename Net::ValueNet::Cache cache;
        net_.vf.forward(x, v, cache, ctx);
        for (std::size_t j = 0; j < which.size(); ++j) values[which[j]] = v[j];
    }

    NavPpoConfig cfg_;
    typename Env::Params env_params_;
    std::uint64_t seed_;
    Rng rng_;  // never advanced: every draw is a split by counters, so the state is the counters
    ThreadPool* pool_;
    Net net_;
    Extractor fx_;
    optim::ParamList<float> params_;
    std::optional<optim::AdamW<float>> opt_;
    std::optional<AuxTrainer<Extractor>> aux_;
    std::vector<Env> envs_;
    std::vector<std::uint64_t> episode_;        // (envs) episodes begun, minus 1
    std::vector<double> episode_return_;        // (envs)
    std::vector<std::vector<float>> actions_log_;  // (envs) actions since the episode began, for replay
    RolloutBuffer<observation_dim, action_dim> buffer_;
    std::vector<std::uint8_t> images_;          // (steps, envs, H, W, 3), end-to-end only
    std::array<std::vector<float>, 2> feature_range_;  // (feature_size) observed min and max per feature
    std::array<std::uint64_t, 2> counters_{};   // environment steps, updates
    std::uint64_t lr_horizon_ = 1;
    NavStats stats_;
    std::vector<NavEpisode> last_finished_;
    Tensor<image_shape> images_now_;
    std::vector<float> feats_;
    Tensor<ObsShape> x_;
    Tensor<Shape<action_dim>> mean_;
    Tensor<Shape<1>> value_;
    typename Net::PolicyNet::Cache pi_cache_;
    typename Net::ValueNet::Cache vf_cache_;
};

}  // namespace parallax::rl
