#include "parallax/rl/ppo.hpp"

#include "parallax/rl/pendulum.hpp"

#include <doctest/doctest.h>

#include <vector>

using namespace parallax;

namespace {
rl::PpoConfig pendulum_config()
{
    rl::PpoConfig cfg;  // bench/ppo_pendulum's settings
    cfg.n_steps = 256;
    cfg.batch_size = 256;
    cfg.n_epochs = 5;
    cfg.gamma = 0.9;
    cfg.learning_rate = 1e-3;
    cfg.weight_decay = 0.0;
    cfg.log_std_init = -0.5;
    return cfg;
}
}  // namespace

TEST_CASE("Ppo: a short run on Pendulum improves the deterministic return")
{
    rl::Ppo<3, 1> ppo(pendulum_config(), 1000);
    std::vector<rl::Pendulum> envs(8);
    const double before = ppo.evaluate(rl::Pendulum{}, 10, 77);
    std::size_t updates = 0;
    ppo.learn(envs, 120'000, [&](const rl::PpoStats& st) {
        ++updates;
        CHECK(std::isfinite(st.policy_loss));
        CHECK(std::isfinite(st.value_loss));
        return true;
    });
    const double after = ppo.evaluate(rl::Pendulum{}, 10, 77);
    MESSAGE("Pendulum return " << before << " -> " << after << " after " << ppo.stats().steps << " steps");
    CHECK(updates == 120'000 / (256 * 8));
    CHECK(ppo.stats().steps == updates * 256 * 8);
    CHECK(after > before + 400);  // bench/ppo_pendulum: about -1200 -> -500 by 115k steps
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
