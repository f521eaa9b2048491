#include "parallax/rl/ppo.hpp"

#include "parallax/rl/pendulum.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

using namespace parallax;

namespace {
rl::PpoConfig pendulum_config()
{
    rl::PpoConfig cfg;  // bench/ppo_pendulum's settings
    cfg.n_steps = 256;
    cfg.batch_size = 64;
    cfg.n_epochs = 5;
    cfg.gamma = 0.95;
    cfg.learning_rate = 2e-3;
    cfg.weight_decay = 0.0;
    cfg.log_std_init = 1.0;
    cfg.normalize_rewards = true;
    return cfg;
}
}  // namespace

TEST_CASE("Ppo: bench/ppo_pendulum's settings solve Pendulum (deterministic return >= -200) within 40k steps")
{
    rl::Ppo<3, 1> ppo(pendulum_config(), 1000);
    std::vector<rl::Pendulum> envs(8);
    const double before = ppo.evaluate(rl::Pendulum{}, 100, 77);
    double after = before;
    std::size_t updates = 0;
    ppo.learn(envs, 40'960, [&](const rl::PpoStats& st) {
        ++updates;
        CHECK(std::isfinite(st.policy_loss));
        CHECK(std::isfinite(st.value_loss));
        after = ppo.evaluate(rl::Pendulum{}, 100, 77);
        return after < -200;
    });
    MESSAGE("Pendulum return " << before << " -> " << after << " after " << ppo.stats().steps << " steps");
    CHECK(ppo.stats().steps == updates * 256 * 8);
    CHECK(before < -1000);  // the untrained policy (a near-zero torque) does not swing up
    CHECK(after >= -200);   // bench/ppo_pendulum: 50 seeds all solve within 22.5k steps
}

TEST_CASE("Ppo: one seed fixes the run")
{
    auto run = [](std::uint64_t seed) {
        rl::Ppo<3, 1> ppo(pendulum_config(), seed);
        std::vector<rl::Pendulum> envs(2);
        ppo.learn(envs, 2 * 256 * 2, [](const rl::PpoStats&) { return true; });
        return std::vector<float>(ppo.net().pi.get<4>().weight.value.data(), ppo.net().pi.get<4>().weight.value.data() + 64);
    };
    CHECK(run(3) == run(3));
    CHECK(run(3) != run(4));
}

namespace {
// Rewards 1, 2, 3, then the episode terminates (no bootstrap), so the scaled rewards are known.
struct CountingEnv {
    static constexpr std::size_t observation_dim = 1, action_dim = 1;
    using Observation = std::array<float, 1>;
    using Action = std::array<float, 1>;
    static constexpr rl::Box<Shape<1>> observation_space{{0.f}, {3.f}};
    static constexpr rl::Box<Shape<1>> action_space{{-1.f}, {1.f}};
    struct StepResult {
        Observation observation;
        float reward = 0;
        bool terminated = false;
        bool truncated = false;
    };
    int t = 0;
    Observation reset(std::uint64_t) { t = 0; return {0.f}; }
    StepResult step(const Action&)
    {
        ++t;
        return {{float(t)}, float(t), t == 3, false};
    }
};
}  // namespace

TEST_CASE("Ppo: normalize_rewards divides by the running std of the discounted return (VecNormalize)")
{
    rl::PpoConfig cfg;
    cfg.n_steps = 7;
    cfg.batch_size = 7;
    cfg.n_epochs = 1;
    cfg.gamma = 0.5;
    cfg.normalize_rewards = true;
    rl::Ppo<1, 1> ppo(cfg, 5);
    std::vector<CountingEnv> envs(1);
    std::vector<float> scaled;
    ppo.learn(envs, 7, [&](const rl::PpoStats&) {
        scaled = ppo.buffer().rewards;
        return true;
    });
    REQUIRE(scaled.size() == 7);
    // Discounted returns restart after each episode: 1, 2.5, 4.25, 1, 2.5, 4.25, 1.
    std::vector<double> returns;
    double ret = 0;
    for (int step = 0; step < 7; ++step) {
        const int r = step % 3 + 1;
        ret = (r == 1 ? 0.0 : 0.5 * ret) + r;
        returns.push_back(ret);
        // Statistics of every return so far plus SB3's prior (mean 0, var 1, count 1e-4), two-pass.
        const double prior = 1e-4, count = prior + double(returns.size());
        double mean = 0;
        for (double x : returns) mean += x;
        mean /= count;
        double var = prior * (1.0 + mean * mean);
        for (double x : returns) var += (x - mean) * (x - mean);
        var /= count;
        const double expected = std::min(10.0, r / std::sqrt(var + 1e-8));  // clip_reward 10
        CHECK(scaled[std::size_t(step)] == doctest::Approx(expected).epsilon(1e-5));
    }
    CHECK(ppo.return_norm().count == doctest::Approx(7 + 1e-4));
}

TEST_CASE("Ppo: evaluate runs the episodes side by side with the same result as one by one")
{
    rl::Ppo<3, 1> ppo(pendulum_config(), 11);
    double total = 0;
    Rng root(77);
    for (std::size_t k = 0; k < 6; ++k) {
        rl::Pendulum env;
        auto obs = env.reset(root.split(k).next_u64());
        for (;;) {
            const auto res = env.step(ppo.act_deterministic<rl::Pendulum>(obs));
            total += res.reward;
            if (res.terminated || res.truncated) break;
            obs = res.observation;
        }
    }
    CHECK(ppo.evaluate(rl::Pendulum{}, 6, 77) == doctest::Approx(total / 6).epsilon(1e-6));
}
