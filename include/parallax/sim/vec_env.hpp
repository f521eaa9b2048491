// parallax/sim/vec_env.hpp: N environments stepped in parallel on the thread pool, auto-resetting.
//
// Env i draws its episodes from its own stream: episode k uses Rng(seed).split(i).split(k), so
// every result depends on the seed only, never on the thread count or on which thread ran what.
// After step(), observation(i) is what the policy sees next: for an env whose episode just ended
// that is the next episode's first observation (SB3's convention), and final_observation(i) keeps
// the terminal one (to bootstrap truncated episodes). images() / nav() hold all N, batch-major.
//   parallax::sim::VecEnv<parallax::sim::IndoorNavEnv> envs(8, {}, &pool); envs.reset(1);
//   envs.step(actions);   // actions: N x Env::Action; then envs.transition(i).reward, envs.images()
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/shape.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/core/thread_pool.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

namespace parallax::sim {

template <class Env>
concept SteppableEnv = requires(Env& e, const Rng& rng, const typename Env::Action& a) {
    typename Env::Params;
    typename Env::Observation;
    typename Env::image_shape;
    Env::nav_dim;
    e.reset(rng);
    e.step(a).reward;
    e.observation();
    { e.done() } -> std::convertible_to<bool>;
};

template <SteppableEnv Env>
class VecEnv {
public:
    using env_type = Env;
    using Action = typename Env::Action;
    using Observation = typename Env::Observation;
    using image_shape = typename Env::image_shape;
    static constexpr std::size_t nav_dim = Env::nav_dim;
    using Info = decltype(std::declval<typename Env::StepResult&>().info);

    // What happened in env i's last step (its observation is observation(i)).
    struct Transition {
        float reward = 0.f;
        bool terminated = false;
        bool truncated = false;
        Info info{};
    };

    VecEnv(std::size_t n, const typename Env::Params& params, ThreadPool* pool = nullptr) : pool_(pool)
    {
        PARALLAX_ASSERT(n > 0, "parallax::sim::VecEnv: needs at least one environment");
        envs_.reserve(n);
        for (std::size_t i = 0; i < n; ++i) envs_.emplace_back(params);
        streams_.assign(n, Rng(0));
        episodes_.assign(n, 0);
        transitions_.resize(n);
        finals_.resize(n);
        images_.resize(n);
        nav_.resize(n);
    }

    std::size_t size() const noexcept { return envs_.size(); }
    Env& env(std::size_t i) { return envs_[i]; }
    const Env& env(std::size_t i) const { return envs_[i]; }
    std::uint64_t episode(std::size_t i) const { return episodes_[i]; }  // episodes env i has begun, minus 1

    void reset(std::uint64_t seed)
    {
        const Rng root(seed);
        for (std::size_t i = 0; i < size(); ++i) {
            streams_[i] = root.split(i);
            episodes_[i] = 0;
        }
        parallel_for(pool_, size(), [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) {
                envs_[i].reset(streams_[i].split(0));
                transitions_[i] = {};
                gather(i);
            }
        });
        started_ = true;
    }

    void step(std::span<const Action> actions)
    {
        PARALLAX_ASSERT(started_, "parallax::sim::VecEnv::step: call reset(seed) first");
        PARALLAX_ASSERT(actions.size() == size(), "parallax::sim::VecEnv::step: one action per environment");
        parallel_for(pool_, size(), [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) {
                const auto& r = envs_[i].step(actions[i]);
                transitions_[i] = {r.reward, r.terminated, r.truncated, r.info};
                if (r.terminated || r.truncated) {
                    finals_[i] = r.observation;
                    envs_[i].reset(streams_[i].split(++episodes_[i]));
                }
                gather(i);
            }
        });
    }

    const Transition& transition(std::size_t i) const { return transitions_[i]; }
    bool done(std::size_t i) const { return transitions_[i].terminated || transitions_[i].truncated; }
    const Observation& observation(std::size_t i) const { return envs_[i].observation(); }
    // The terminal observation of env i's last episode; meaningful in the step where done(i).
    const Observation& final_observation(std::size_t i) const { return finals_[i]; }
    const Tensor<image_shape>& images() const noexcept { return images_; }    // (N, H, W, 3), in [0, 1]
    const Tensor<Shape<nav_dim>>& nav() const noexcept { return nav_; }       // (N, nav_dim)

private:
    void gather(std::size_t i)
    {
        const Observation& o = envs_[i].observation();
        std::copy(o.image.begin(), o.image.end(), images_.sample(i));
        std::copy(o.nav.begin(), o.nav.end(), nav_.sample(i));
    }

    ThreadPool* pool_;
    std::vector<Env> envs_;
    std::vector<Rng> streams_;
    std::vector<std::uint64_t> episodes_;
    std::vector<Transition> transitions_;
    std::vector<Observation> finals_;
    Tensor<image_shape> images_;
    Tensor<Shape<nav_dim>> nav_;
    bool started_ = false;
};

}  // namespace parallax::sim
