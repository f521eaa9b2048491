// parallax/rl/nav_ppo.hpp: PPO for vision-based navigation on [image features, nav vector] (SPEC §4, Decisions 15-20).
//
// N NavEnvs are stepped in parallel; each step the extractor encodes the left images (the privileged
// GroundTruthDepth reads the frames' depth instead), the Gaussian policy (ActorCritic<feature_size +
// nav_dim, 4>) acts on [features, nav / bounds], and an auxiliary extractor's trainer takes its AdamW
// steps on the frames, inline or on its own thread (rl/aux_schedule.hpp). Buffer choice: auxiliary
// extractors are detached, so the buffer stores the features computed at collection time (what the
// policy saw; memory n_steps * n_envs * feature_size floats). The end-to-end encoder is trained by
// the PPO loss, so its buffer stores the images (RGB8) and re-encodes each minibatch. As SB3's
// VecNormalize, observations [features, nav] can be normalised by running statistics updated on the
// collected batches (ppo.normalize_observations; evaluation uses them frozen) and rewards divided by
// the running std of the discounted return (ppo.normalize_rewards).
//
// Data parallel (`distribute`, core/data_parallel.hpp): rank r of R steps cfg.n_envs = E environments,
// indices [r E, (r + 1) E) of one agent with G = R E, and renders, encodes and acts for them alone.
// Everything else is the G-environment agent's, mirrored on every rank: after each vector step the
// ranks all-gather their environments' transitions (observation, action, log-prob, reward, flags; the
// images too for the end-to-end encoder), so every rank fills the same rollout buffer, folds the same
// rewards into the return normaliser and the same observations into the observation statistics, in
// environment order, and runs the same PPO update on it. R ranks x E environments is therefore the
// G-environment agent of one process, to the last bit (noise and episodes are drawn per global
// environment), and a checkpoint is the same file either way (any rank may write it; all hold it).
// Auxiliary extractors: the frames are gathered too, every rank's trainer sees all G environments'
// frames in order and trains on its share of each batch (rl/aux_trainer.hpp), so the extractor's
// weights stay the same on every rank; that part is the one-process agent up to the order of the
// gradient additions and BatchNorm's per-share batch statistics, not to the bit.
//   parallax::rl::NavPpo<IndoorNavEnv, Extractor> agent(cfg, env_params, seed, total_steps, &pool);
//   agent.rollout(on_step); agent.update();   auto eps = agent.evaluate(10, eval_seed);
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/data_parallel.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/optim/adamw.hpp"
#include "parallax/rl/actor_critic.hpp"
#include "parallax/rl/aux_schedule.hpp"
#include "parallax/rl/aux_trainer.hpp"
#include "parallax/rl/ppo.hpp"
#include "parallax/rl/ppo_loss.hpp"
#include "parallax/rl/ppo_update.hpp"
#include "parallax/rl/rollout_buffer.hpp"
#include "parallax/rl/running_norm.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <memory>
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
    std::string aux_schedule = "async";  // sync (the reference: inline) | async (own thread, weights swapped after each update; Decision 21)
    std::size_t aux_threads = 1;         // async: the trainer's thread pool
    bool scale_nav = true;       // nav / observation bounds (Decision 15), so every input is O(1)

    template <class V>
    void fields(V& v)
    {
        v("ppo", ppo);
        v("n_envs", n_envs);
        v("aux", aux);
        v("aux_schedule", aux_schedule);
        v("aux_threads", aux_threads);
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

// Wall seconds of the last rollout + update by component, as measured on the calling thread; aux_busy
// is the trainer's own time (on its thread when async, where only aux_wait holds the caller up).
struct NavTimes {
    double env = 0, encode = 0, policy = 0, aux = 0, aux_wait = 0, ppo = 0, bookkeeping = 0, aux_busy = 0;
    double total() const noexcept { return env + encode + policy + aux + aux_wait + ppo + bookkeeping; }
};

struct NavStats {
    std::uint64_t steps = 0, updates = 0;
    std::size_t episodes = 0;  // finished in the last rollout
    double mean_return = NAN, mean_progress = NAN, success_rate = NAN;
    double aux_loss = NAN;     // mean auxiliary loss over the last rollout
    double policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0, grad_norm = 0;
    NavTimes times;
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
    static constexpr bool privileged = requires { requires Extractor::uses_depth; };  // fed the simulator's depth
    static constexpr bool auxiliary = !end_to_end && !privileged;
    using image_shape = typename Env::image_shape;
    using Net = ActorCritic<observation_dim, action_dim, 64, float>;
    using ObsShape = Shape<observation_dim>;
    using Action = typename Env::Action;
    static constexpr std::size_t image_bytes = image_shape::size;
    static constexpr std::size_t pixels = image_shape::dim(0) * image_shape::dim(1);
    static_assert(std::is_same_v<image_shape, typename Extractor::image_shape>,
                  "parallax::rl::NavPpo: the extractor's image shape must equal the environment's camera image");
    static_assert(action_dim == 4, "parallax::rl::NavPpo: the navigation action is (vx, vy, vz, w_z)");

    NavPpo(const NavPpoConfig& cfg, const typename Env::Params& env_params, std::uint64_t seed, std::uint64_t total_steps,
           ThreadPool* pool = nullptr)
        : cfg_(cfg), env_params_(env_params), seed_(seed), rng_(seed), pool_(pool)
    {
        PARALLAX_ASSERT(cfg.n_envs > 0 && cfg.ppo.n_steps > 0 && cfg.ppo.batch_size > 0 && cfg.ppo.n_epochs > 0,
                        "parallax::rl::NavPpo: n_envs, n_steps, batch_size and n_epochs must be > 0");
        PARALLAX_ASSERT(cfg.aux_schedule == "sync" || cfg.aux_schedule == "async", "parallax::rl::NavPpo: aux_schedule must be sync or async");
        Rng init_net = rng_.split(0).split(0), init_fx = rng_.split(0).split(1);
        net_.init(init_net, cfg.ppo.log_std_init);
        fx_.init(init_fx);
        params_.add(net_, "policy");
        if constexpr (end_to_end) params_.add(fx_, "extractor");
        opt_.emplace(params_, optim::AdamWOptions{.lr = cfg.ppo.learning_rate, .eps = cfg.ppo.adam_eps, .weight_decay = cfg.ppo.weight_decay},
                     std::vector<optim::ParamGroup>{}, pool);
        if constexpr (auxiliary)
            aux_.emplace(fx_, cfg.aux, std::max<std::uint64_t>(1, total_steps / cfg.aux.every), rng_.split(4).key(), cfg.aux_schedule == "async",
                         cfg.aux_threads, pool);
        const std::size_t n = cfg.n_envs;
        envs_.reserve(n);
        for (std::size_t e = 0; e < n; ++e) envs_.emplace_back(env_params_);
        episode_.assign(n, 0);
        episode_return_.assign(n, 0.0);
        discounted_.assign(n, 0.0);
        if (cfg.ppo.normalize_observations) obs_norm_ = std::make_unique<RunningNorm<observation_dim>>();
        actions_log_.assign(n, {});
        act_.resize(n);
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
    std::size_t steps_per_rollout() const noexcept { return cfg_.ppo.n_steps * global_envs(); }
    Env& env(std::size_t i) { return envs_[i]; }  // this rank's i-th environment
    const DataParallel& group() const noexcept { return dp_; }
    std::size_t global_envs() const noexcept { return episode_.size(); }  // G: every rank's environments

    // Steps this rank's environments as global environments [rank E, (rank + 1) E) of a G = size E
    // agent (see the header comment), from rank 0's parameters. Call right after construction, before
    // a checkpoint is loaded (the loaded state is the G-environment agent's). `aux`: the same ranks as
    // `dp`, for the auxiliary trainer's gradients; with the asynchronous schedule it must be a group of
    // its own (its thread runs collectives while this one does: dist, a duplicated communicator).
    void distribute(DataParallel dp, DataParallel aux = {})
    {
        dp.validate();
        PARALLAX_ASSERT(counters_[0] == 0, "parallax::rl::NavPpo::distribute: call it before the first rollout");
        PARALLAX_ASSERT(!auxiliary || (aux.size == dp.size && aux.rank == dp.rank),
                        "parallax::rl::NavPpo::distribute: an auxiliary extractor needs the auxiliary trainer's group (the same ranks)");
        if constexpr (auxiliary) aux_->distribute(std::move(aux));
        dp_ = std::move(dp);
        const std::size_t n = envs_.size(), g = n * std::size_t(dp_.size);
        first_env_ = n * std::size_t(dp_.rank);
        episode_.assign(g, 0);
        episode_return_.assign(g, 0.0);
        discounted_.assign(g, 0.0);
        actions_log_.assign(g, {});
        buffer_.resize(cfg_.ppo.n_steps, g);
        if constexpr (end_to_end) images_.assign(buffer_.size() * image_bytes, 0);
        for (std::size_t e = 0; e < n; ++e) envs_[e].reset(episode_rng(first_env_ + e, 0));
        if (!dp_.distributed()) return;
        visit_parameters([&](std::string_view, auto& p) { dp_.broadcast(p.value.data(), p.value.size() * sizeof(*p.value.data())); });
        visit_buffers([&](std::string_view, auto& t) { dp_.broadcast(t.data(), t.size() * sizeof(*t.data())); });
    }
    const RolloutBuffer<observation_dim, action_dim>& buffer() const noexcept { return buffer_; }  // the last rollout

    // One rollout of n_steps vector steps; on_step(steps so far) after each (for progress bars).
    template <class OnStep>
    void rollout(OnStep&& on_step)
    {
        using Clock = std::chrono::steady_clock;
        auto lap = [](Clock::time_point& t) {
            const auto now = Clock::now();
            const double s = std::chrono::duration<double>(now - t).count();
            t = now;
            return s;
        };
        const std::size_t n = envs_.size(), g_envs = global_envs(), first = first_env_;  // this rank's envs are [first, first + n)
        Context eval{Mode::eval, pool_};
        stats_.times = {};
        NavTimes& tm = stats_.times;
        auto t = Clock::now();
        if constexpr (auxiliary) aux_->begin(buffer_.size());
        tm.aux_wait += lap(t);
        finished_.clear();
        local_actions_.resize(n * action_dim), local_log_probs_.resize(n), steps_.resize(n), all_steps_.resize(g_envs);
        for (std::size_t step = 0; step < cfg_.ppo.n_steps; ++step) {
            observe(eval);  // x_ (n, ObsDim)
            tm.encode += lap(t);
            net_.pi.forward(x_, mean_, pi_cache_, eval);
            Rng step_rng = rng_.split(1).split(counters_[0] / g_envs);
            for (std::size_t e = 0; e < n; ++e) {
                Rng noise = step_rng.split(first + e);
                float* stored = local_actions_.data() + e * action_dim;
                for (std::size_t k = 0; k < action_dim; ++k) {
                    stored[k] = mean_(e, k) + std::exp(net_.log_std.value[k]) * noise.normal();
                    act_[e][k] = std::clamp(stored[k], Env::action_space.low[k], Env::action_space.high[k]);
                }
                local_log_probs_[e] = float(gaussian_log_prob<action_dim>(stored, mean_.sample(e), net_.log_std.data()));
            }
            const std::size_t row = step * g_envs;  // the step's first entry in the (steps, G) buffer
            dp_.gather(local_actions_.data(), n * action_dim, buffer_.actions.data() + row * action_dim);
            dp_.gather(x_.data(), n * observation_dim, buffer_.observations.data() + row * observation_dim);
            dp_.gather(local_log_probs_.data(), n, buffer_.log_probs.data() + row);
            tm.policy += lap(t);
            if constexpr (end_to_end) {
                local_images_.resize(n * image_bytes);
                for (std::size_t e = 0; e < n; ++e)
                    std::copy_n(envs_[e].left_frame().rgb.data(), image_bytes, local_images_.data() + e * image_bytes);
                dp_.gather(local_images_.data(), n * image_bytes, images_.data() + row * image_bytes);
            }
            if constexpr (auxiliary) {
                if (dp_.distributed()) add_gathered_frames();
                else
                    for (std::size_t e = 0; e < n; ++e) {
                        const auto& l = envs_[e].left_frame();
                        aux_->add(l.rgb.data(), env_params_.render_right ? envs_[e].right_frame().rgb.data() : nullptr, l.depth.data());
                    }
                tm.aux += lap(t);
            }
            parallel_for(pool_, n, [&](std::size_t b, std::size_t end) {
                for (std::size_t e = b; e < end; ++e) envs_[e].step(act_[e]);
            });
            tm.env += lap(t);
            for (std::size_t e = 0; e < n; ++e) {
                const auto& r = envs_[e].last();
                StepRecord& s = steps_[e];
                s.action = act_[e];
                s.reward = r.reward, s.progress = r.info.progress, s.steps = std::uint64_t(r.info.steps);
                s.terminated = r.terminated, s.truncated = r.truncated, s.success = r.info.success, s.collision = r.info.collision;
            }
            dp_.gather(steps_.data(), n, all_steps_.data());
            truncated_.clear();
            for (std::size_t g = 0; g < g_envs; ++g) {  // every environment's bookkeeping, in environment order, on every rank
                const StepRecord& r = all_steps_[g];
                actions_log_[g].insert(actions_log_[g].end(), r.action.begin(), r.action.end());
                episode_return_[g] += r.reward;
                buffer_.rewards[row + g] = scale_reward(g, r.reward, r.terminated || r.truncated);
                buffer_.done[row + g] = r.terminated || r.truncated;
                if (r.truncated && !r.terminated) truncated_.push_back(g);
            }
            if (!truncated_.empty()) {  // bootstrap the time limit with V(final observation), as SB3
                bootstrap_values(truncated_, eval);
                for (std::size_t j = 0; j < truncated_.size(); ++j)
                    buffer_.rewards[row + truncated_[j]] += float(cfg_.ppo.gamma * bootstrap_all_[truncated_[j]]);
            }
            for (std::size_t g = 0; g < g_envs; ++g) {
                const StepRecord& r = all_steps_[g];
                if (!(r.terminated || r.truncated)) continue;
                NavEpisode ep;
                ep.episode_return = episode_return_[g];
                ep.progress = r.progress;
                ep.success = r.success;
                ep.collision = r.collision;
                ep.steps = std::size_t(r.steps);
                finished_.push_back(std::move(ep));
                episode_return_[g] = 0;
                actions_log_[g].clear();
                ++episode_[g];
                if (g >= first && g < first + n) envs_[g - first].reset(episode_rng(g, episode_[g]));
            }
            counters_[0] += g_envs;
            on_step(counters_[0]);
            tm.bookkeeping += lap(t);
        }
        // The value net does not change during the rollout: V of every stored observation in one
        // batched forward (the same numbers as step by step), then V after the last step for GAE.
        auto all_x = Tensor<ObsShape>::view(buffer_.observations.data(), buffer_.size());
        auto all_values = Tensor<Shape<1>>::view(buffer_.values.data(), buffer_.size());
        net_.vf.forward(all_x, all_values, vf_cache_, eval);
        tm.policy += lap(t);
        observe(eval, false);
        tm.encode += lap(t);
        last_x_.resize(g_envs);
        dp_.gather(x_.data(), n * observation_dim, last_x_.data());
        net_.vf.forward(last_x_, value_, vf_cache_, eval);
        buffer_.compute_gae(value_.data(), cfg_.ppo.gamma, cfg_.ppo.gae_lambda);
        if (dp_.distributed()) merge_feature_ranges();
        stats_.steps = counters_[0];
        stats_.episodes = finished_.size();
        stats_.mean_return = stats_.mean_progress = stats_.success_rate = NAN;
        if (!finished_.empty()) {
            double r = 0, p = 0, s = 0;
            for (const auto& ep : finished_) r += ep.episode_return, p += ep.progress, s += ep.success ? 1 : 0;
            const double m = double(finished_.size());
            stats_.mean_return = r / m, stats_.mean_progress = p / m, stats_.success_rate = s / m;
        }
        tm.bookkeeping += lap(t);
    }
    // Episodes that ended during the last rollout.
    const std::vector<NavEpisode>& finished_episodes() const noexcept { return finished_; }

    // PPO epochs over the rollout just collected (rl/ppo_update.hpp); then (async) the auxiliary
    // trainer's weights reach the policy.
    void update()
    {
        const auto t0 = std::chrono::steady_clock::now();
        if (cfg_.ppo.linear_lr_decay) opt_->set_lr(cfg_.ppo.learning_rate * std::max(0.0, 1.0 - double(counters_[0]) / double(lr_horizon_)));
        const Rng shuffle = rng_.split(2).split(counters_[1]), batches = rng_.split(5).split(counters_[1]);
        PpoUpdateStats s;
        if constexpr (end_to_end) s = ppo_update(net_, params_, *opt_, buffer_, cfg_.ppo, shuffle, batches, pool_, EndToEndFeatures(*this));
        else s = ppo_update(net_, params_, *opt_, buffer_, cfg_.ppo, shuffle, batches, pool_, IdentityFeatures{});
        ++counters_[1];
        stats_.updates = counters_[1];
        record_update(stats_, s);
        stats_.entropy = net_.entropy();
        const auto t1 = std::chrono::steady_clock::now();
        stats_.times.ppo += std::chrono::duration<double>(t1 - t0).count();
        if constexpr (auxiliary) {
            aux_->finish();
            stats_.aux_loss = aux_->take_mean_loss();
            const auto [busy, wait] = aux_->take_times();
            stats_.times.aux_busy = busy;
            stats_.times.aux_wait += wait;
        }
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
        std::vector<float> feats;
        Tensor<ObsShape> x;
        Tensor<Shape<action_dim>> mean;
        typename Net::PolicyNet::Cache cache;
        Rng mask_rng = root.split(1u << 20);
        std::uint64_t t = 0;
        while (!active.empty()) {
            const std::size_t m = active.size();
            feats.resize(m * feature_size);
            encode(envs, active, feats.data(), eval);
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
            if (cfg_.ppo.normalize_observations) obs_norm_->normalize(x.data(), x.data(), m);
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
    // Fixed-size state: both optimizers, counters, per-env episode indices, returns and discounted
    // returns, the reward scaler, feature ranges. Call between update() and the next rollout().
    template <class F>
    void visit_state(F&& f)
    {
        opt_->visit_state([&](std::string_view name, auto s) { f(std::string_view("ppo_optimizer." + std::string(name)), s); });
        if constexpr (auxiliary)
            aux_->visit_state([&](std::string_view name, auto s) { f(std::string_view("aux." + std::string(name)), s); });
        f(std::string_view("counters"), std::span<std::uint64_t>(counters_));
        f(std::string_view("episode_index"), std::span<std::uint64_t>(episode_));
        f(std::string_view("episode_return"), std::span<double>(episode_return_));
        f(std::string_view("discounted_return"), std::span<double>(discounted_));
        f(std::string_view("return_norm"), std::span<double>(return_norm_));
        if (cfg_.ppo.normalize_observations) {
            f(std::string_view("observation_norm.mean"), std::span<double>(obs_norm_->mean));
            f(std::string_view("observation_norm.var"), std::span<double>(obs_norm_->var));
            f(std::string_view("observation_norm.count"), std::span<double>(&obs_norm_->count, 1));
        }
        f(std::string_view("feature_min"), std::span<float>(feature_range_[0]));
        f(std::string_view("feature_max"), std::span<float>(feature_range_[1]));
    }
    // Variable-size state: each environment's actions since its episode began (all G environments'). With
    // the episode index it rebuilds the environment exactly (NavEnv is a pure function of seed and actions).
    void save_blobs(std::map<std::string, std::vector<std::byte>, std::less<>>& blobs) const
    {
        for (std::size_t e = 0; e < actions_log_.size(); ++e) {
            auto& b = blobs["env." + std::to_string(e) + ".actions"];
            b.resize(actions_log_[e].size() * sizeof(float));
            if (!b.empty()) std::memcpy(b.data(), actions_log_[e].data(), b.size());
        }
    }
    // After the model and visit_state were loaded: replays every environment to where it was.
    void load_blobs(const std::map<std::string, std::vector<std::byte>, std::less<>>& blobs)
    {
        for (std::size_t e = 0; e < actions_log_.size(); ++e) {
            const auto it = blobs.find("env." + std::to_string(e) + ".actions");
            PARALLAX_ASSERT(it != blobs.end() && it->second.size() % (action_dim * sizeof(float)) == 0,
                            "parallax::rl::NavPpo::load_blobs: an environment's action log is missing or damaged");
            actions_log_[e].resize(it->second.size() / sizeof(float));
            if (!it->second.empty()) std::memcpy(actions_log_[e].data(), it->second.data(), it->second.size());
        }
        parallel_for(pool_, envs_.size(), [&](std::size_t b, std::size_t end) {  // this rank's environments
            for (std::size_t e = b; e < end; ++e) {
                const std::size_t g = first_env_ + e;
                envs_[e].reset(episode_rng(g, episode_[g]));
                const auto& log = actions_log_[g];
                for (std::size_t k = 0; k < log.size(); k += action_dim) {
                    Action a;
                    std::copy_n(log.data() + k, action_dim, a.begin());
                    PARALLAX_ASSERT(!envs_[e].done(), "parallax::rl::NavPpo::load_blobs: a replayed episode ended early (different environment parameters?)");
                    envs_[e].step(a);
                }
            }
        });
        if constexpr (auxiliary) aux_->after_load();
        stats_.steps = counters_[0];
        stats_.updates = counters_[1];
    }

private:
    // The end-to-end baseline's feature stage: each minibatch's stored images re-encoded (train mode),
    // and the policy's and the value's gradients meeting in the shared encoder (SB3).
    struct EndToEndFeatures {
        NavPpo& a;
        Tensor<image_shape> images;
        std::vector<float> feats, dfeats;

        explicit EndToEndFeatures(NavPpo& agent) : a(agent) {}

        void forward(const std::size_t* idx, std::size_t mb, Tensor<ObsShape>& x, Context& ctx)
        {
            constexpr float scale = 1.f / 255.f;
            images.resize(mb);
            for (std::size_t j = 0; j < mb; ++j) {
                const std::uint8_t* img = a.images_.data() + idx[j] * image_bytes;
                for (std::size_t k = 0; k < image_bytes; ++k) images.sample(j)[k] = float(img[k]) * scale;
            }
            feats.resize(mb * feature_size);
            a.fx_.forward(images, feats.data(), ctx);
            for (std::size_t j = 0; j < mb; ++j) std::copy_n(feats.data() + j * feature_size, feature_size, x.sample(j));
        }
        void backward(const Tensor<ObsShape>& dx_pi, const Tensor<ObsShape>& dx_vf, Context& ctx)
        {
            const std::size_t mb = images.batch();
            dfeats.resize(mb * feature_size);
            for (std::size_t j = 0; j < mb; ++j)
                for (std::size_t k = 0; k < feature_size; ++k) dfeats[j * feature_size + k] = dx_pi(j, k) + dx_vf(j, k);
            a.fx_.backward(images, dfeats.data(), ctx);
        }
    };

    Rng episode_rng(std::size_t env, std::uint64_t episode) const { return rng_.split(3).split(env).split(episode); }

    static std::array<float, 3> position(const Env& env)
    {
        const auto& p = env.state().position;
        return {float(p.x()), float(p.y()), float(p.z())};
    }

    // Inference-mode features of envs[which[j]]'s current observations: (which.size(), feature_size).
    void encode(const std::vector<Env>& envs, const std::vector<std::size_t>& which, float* feats, Context& ctx)
    {
        const std::size_t m = which.size();
        if constexpr (privileged) {
            depth_now_.resize(m * pixels);
            for (std::size_t j = 0; j < m; ++j) std::copy_n(envs[which[j]].left_frame().depth.data(), pixels, depth_now_.data() + j * pixels);
            fx_.features_from_depth(depth_now_.data(), m, feats);
        } else {
            images_now_.resize(m);
            for (std::size_t j = 0; j < m; ++j) std::copy_n(envs[which[j]].observation().image.data(), image_shape::size, images_now_.sample(j));
            if constexpr (end_to_end) {
                Context eval{Mode::eval, ctx.pool};
                fx_.forward(images_now_, feats, eval);
            } else {
                fx_.features(images_now_, feats, ctx);
            }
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

    // x_ from every environment's current observation; also tracks the features' observed range and
    // (update_norm) folds the batch into the observation statistics.
    void observe(Context& ctx, bool update_norm = true)
    {
        const std::size_t n = envs_.size();
        if (all_.size() != n) {
            all_.resize(n);
            std::iota(all_.begin(), all_.end(), std::size_t{0});
        }
        feats_.resize(n * feature_size);
        encode(envs_, all_, feats_.data(), ctx);
        x_.resize(n);
        for (std::size_t e = 0; e < n; ++e) {
            const float* f = feats_.data() + e * feature_size;
            for (std::size_t k = 0; k < feature_size; ++k) {
                feature_range_[0][k] = std::min(feature_range_[0][k], f[k]);
                feature_range_[1][k] = std::max(feature_range_[1][k], f[k]);
            }
            assemble(f, envs_[e].observation().nav.data(), x_.sample(e));
        }
        if (cfg_.ppo.normalize_observations) {
            if (update_norm && dp_.distributed()) {  // the statistics of the G-environment batch, in environment order
                raw_all_.resize(global_envs() * observation_dim);
                dp_.gather(x_.data(), n * observation_dim, raw_all_.data());
                obs_norm_->update(raw_all_.data(), global_envs());
            } else if (update_norm) {
                obs_norm_->update(x_.data(), n);
            }
            obs_norm_->normalize(x_.data(), x_.data(), n);
        }
    }

    // bootstrap_all_[g] = V(the final observation of global environment g), for every g in `which`
    // (global indices, ascending): each rank computes its own environments', then they are gathered.
    void bootstrap_values(const std::vector<std::size_t>& which, Context& ctx)
    {
        const std::size_t n = envs_.size();
        local_which_.clear();
        for (std::size_t g : which)
            if (g >= first_env_ && g < first_env_ + n) local_which_.push_back(g - first_env_);
        local_bootstrap_.assign(n, 0.f);
        if (!local_which_.empty()) {
            const std::size_t m = local_which_.size();
            bootstrap_feats_.resize(m * feature_size);
            encode(envs_, local_which_, bootstrap_feats_.data(), ctx);
            bootstrap_x_.resize(m);
            for (std::size_t j = 0; j < m; ++j)
                assemble(bootstrap_feats_.data() + j * feature_size, envs_[local_which_[j]].observation().nav.data(), bootstrap_x_.sample(j));
            if (cfg_.ppo.normalize_observations) obs_norm_->normalize(bootstrap_x_.data(), bootstrap_x_.data(), m);
            net_.vf.forward(bootstrap_x_, bootstrap_, bootstrap_cache_, ctx);
            for (std::size_t j = 0; j < m; ++j) local_bootstrap_[local_which_[j]] = bootstrap_[j];
        }
        bootstrap_all_.resize(global_envs());
        dp_.gather(local_bootstrap_.data(), n, bootstrap_all_.data());
    }

    // Every rank's frames (left RGB, right RGB when rendered, left depth), gathered and added to the
    // auxiliary trainer in environment order: each rank's trainer sees what one process's would.
    void add_gathered_frames()
    {
        const std::size_t n = envs_.size(), g_envs = global_envs(), rgb = image_bytes;
        const bool right = env_params_.render_right;
        frames_mine_.resize(n * rgb * 2);
        depth_mine_.resize(n * pixels);
        for (std::size_t e = 0; e < n; ++e) {
            std::copy_n(envs_[e].left_frame().rgb.data(), rgb, frames_mine_.data() + e * rgb);
            if (right) std::copy_n(envs_[e].right_frame().rgb.data(), rgb, frames_mine_.data() + (n + e) * rgb);
            std::copy_n(envs_[e].left_frame().depth.data(), pixels, depth_mine_.data() + e * pixels);
        }
        frames_all_.resize(g_envs * rgb * 2);
        depth_all_.resize(g_envs * pixels);
        dp_.gather(frames_mine_.data(), n * rgb * 2, frames_all_.data());  // rank r's block: its left frames, then its right
        dp_.gather(depth_mine_.data(), n * pixels, depth_all_.data());
        for (std::size_t g = 0; g < g_envs; ++g) {
            const std::size_t r = g / n, e = g % n;
            const std::uint8_t* block = frames_all_.data() + r * n * rgb * 2;
            aux_->add(block + e * rgb, right ? block + (n + e) * rgb : nullptr, depth_all_.data() + g * pixels);
        }
    }

    // Each feature's observed range over every rank's environments (min and max: any order gives the same).
    void merge_feature_ranges()
    {
        const std::size_t r = std::size_t(dp_.size);
        range_all_.resize(r * 2 * feature_size);
        range_mine_.resize(2 * feature_size);
        std::copy(feature_range_[0].begin(), feature_range_[0].end(), range_mine_.begin());
        std::copy(feature_range_[1].begin(), feature_range_[1].end(), range_mine_.begin() + std::ptrdiff_t(feature_size));
        dp_.gather(range_mine_.data(), 2 * feature_size, range_all_.data());
        for (std::size_t q = 0; q < r; ++q)
            for (std::size_t k = 0; k < feature_size; ++k) {
                feature_range_[0][k] = std::min(feature_range_[0][k], range_all_[q * 2 * feature_size + k]);
                feature_range_[1][k] = std::max(feature_range_[1][k], range_all_[q * 2 * feature_size + feature_size + k]);
            }
    }

    // VecNormalize(norm_reward=True): the reward divided by the running std of each environment's
    // discounted return (not centred, so its sign survives), clipped to +-reward_clip; the return
    // restarts where an episode ended. Off: the raw reward. return_norm_ = (count, mean, M2).
    float scale_reward(std::size_t e, float reward, bool done)
    {
        if (!cfg_.ppo.normalize_rewards) return reward;
        discounted_[e] = cfg_.ppo.gamma * discounted_[e] + reward;
        auto& [count, mean, m2] = return_norm_;
        count += 1;  // Welford, one return at a time (SB3 folds in one batch of envs per step: same limit)
        const double d = discounted_[e] - mean;
        mean += d / count;
        m2 += d * (discounted_[e] - mean);
        if (done) discounted_[e] = 0;
        const double var = count > 1 ? m2 / count : 1.0;
        return float(std::clamp(double(reward) / std::sqrt(var + 1e-8), -cfg_.ppo.reward_clip, cfg_.ppo.reward_clip));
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
    std::optional<AuxSchedule<Extractor>> aux_;
    std::vector<Env> envs_;
    // Per environment, all G of them (every rank mirrors the G-environment agent's bookkeeping).
    std::vector<std::uint64_t> episode_;        // (envs) episodes begun, minus 1
    std::vector<double> episode_return_;        // (envs)
    std::vector<double> discounted_;            // (envs) discounted returns, for normalize_rewards
    std::array<double, 3> return_norm_{};       // their count, mean, M2
    std::unique_ptr<RunningNorm<observation_dim>> obs_norm_;  // normalize_observations (on the heap: 2 x observation_dim doubles)
    std::vector<std::vector<float>> actions_log_;  // (envs) actions since the episode began, for replay
    RolloutBuffer<observation_dim, action_dim> buffer_;  // (steps, G)
    std::vector<std::uint8_t> images_;          // (steps, G, H, W, 3), end-to-end only
    std::array<std::vector<float>, 2> feature_range_;  // (feature_size) observed min and max per feature
    std::array<std::uint64_t, 2> counters_{};   // environment steps, updates
    std::uint64_t lr_horizon_ = 1;
    NavStats stats_;
    DataParallel dp_;                           // one process unless distribute() was called
    std::size_t first_env_ = 0;                 // global index of envs_[0]
    // What each environment's step returned, as gathered across ranks (trivially copyable).
    struct StepRecord {
        Action action{};  // clipped: what the environment applied (the replay log)
        float reward = 0;
        double progress = 0;
        std::uint64_t steps = 0;
        bool terminated = false, truncated = false, success = false, collision = false;
    };
    // Scratch, sized once: nothing in the step loop allocates after the first rollout.
    std::vector<StepRecord> steps_, all_steps_;
    std::vector<float> local_actions_, local_log_probs_, local_bootstrap_, bootstrap_all_, raw_all_, range_mine_, range_all_;
    std::vector<std::uint8_t> local_images_, frames_mine_, frames_all_;
    std::vector<float> depth_mine_, depth_all_;
    std::vector<std::size_t> local_which_;
    Tensor<ObsShape> last_x_;
    std::vector<NavEpisode> finished_;
    std::vector<Action> act_;
    std::vector<std::size_t> all_, truncated_;
    Tensor<image_shape> images_now_;
    std::vector<float> depth_now_, feats_, bootstrap_feats_;
    Tensor<ObsShape> x_, bootstrap_x_;
    Tensor<Shape<action_dim>> mean_;
    Tensor<Shape<1>> value_, bootstrap_;
    typename Net::PolicyNet::Cache pi_cache_;
    typename Net::ValueNet::Cache vf_cache_, bootstrap_cache_;
};

}  // namespace parallax::rl
