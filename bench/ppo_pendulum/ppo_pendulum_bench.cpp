// bench/ppo_pendulum: wall time and environment steps until PPO's deterministic policy scores at
// least -200 on Pendulum-v1 (mean over 100 evaluation episodes), median over 5 seeds.
//
// Evaluation (100 episodes, 20,000 steps) runs after every `eval_every` rollouts and is not counted
// in the training time. For scale: RLtools' tuned PPO gets there in about 2 s on this machine.
// Any PpoConfig field, n_envs and eval_every can be overridden as key=value.
//   ppo_pendulum_bench [seeds=5] [max_steps=1000000] [key=value ...]
#include "bench.hpp"

#include "parallax/rl/pendulum.hpp"
#include "parallax/rl/ppo.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <type_traits>
#include <vector>

using namespace parallax;

namespace {

// Sets the PpoConfig field `key` from `value`; false when no field has that name.
bool set_field(rl::PpoConfig& cfg, const std::string& key, const std::string& value)
{
    bool found = false;
    auto visit = [&](const char* name, auto& field) {
        if (key != name) return;
        found = true;
        using F = std::remove_cvref_t<decltype(field)>;
        if constexpr (std::is_same_v<F, bool>) field = value == "1" || value == "true";
        else if constexpr (std::is_integral_v<F>) field = F(std::stoull(value));
        else field = F(std::stod(value));
    };
    cfg.fields(visit);
    return found;
}

}  // namespace

int main(int argc, char** argv)
{
    std::size_t seeds = 5, max_steps = 1'000'000, n_envs = 8, eval_every = 4;
    // Pendulum-tuned settings in the spirit of rl-zoo (short horizon: gamma 0.9), no SDE.
    rl::PpoConfig cfg;
    cfg.n_steps = 256;
    cfg.batch_size = 256;
    cfg.n_epochs = 5;
    cfg.gamma = 0.9;
    cfg.gae_lambda = 0.95;
    cfg.learning_rate = 1e-3;
    cfg.weight_decay = 0.0;
    cfg.normalize_observations = false;
    cfg.log_std_init = -0.5;
    std::size_t positional = 0;
    for (int i = 1; i < argc; ++i) {
        const std::string arg = argv[i];
        const auto eq = arg.find('=');
        if (eq == std::string::npos) {
            (positional++ == 0 ? seeds : max_steps) = std::stoul(arg);
            continue;
        }
        const std::string key = arg.substr(0, eq), value = arg.substr(eq + 1);
        if (key == "n_envs") n_envs = std::stoul(value);
        else if (key == "eval_every") eval_every = std::stoul(value);
        else if (!set_field(cfg, key, value)) {
            std::fprintf(stderr, "ppo_pendulum_bench: unknown setting %s\n", key.c_str());
            return 2;
        }
    }
    bench::print_machine("ppo_pendulum: PPO on Pendulum-v1 until the deterministic mean return over 100 episodes >= -200");
    std::printf("# config: %zu envs x %zu steps, minibatch %zu, %zu epochs, gamma %.2f, lambda %.2f, lr %.0e, log_std_init %.2f, "
                "eval every %zu rollouts\n",
                n_envs, cfg.n_steps, cfg.batch_size, cfg.n_epochs, cfg.gamma, cfg.gae_lambda, cfg.learning_rate, cfg.log_std_init,
                eval_every);
    std::vector<double> times, steps;
    for (std::size_t s = 0; s < seeds; ++s) {
        rl::Ppo<3, 1> ppo(cfg, 1000 + s);
        std::vector<rl::Pendulum> envs(n_envs);
        double train_seconds = 0, solved_at = -1;
        std::size_t solved_steps = 0;
        auto t0 = std::chrono::steady_clock::now();
        ppo.learn(envs, max_steps, [&](const rl::PpoStats& st) {
            train_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            bool go_on = true;
            if (st.updates % eval_every == 0) {
                const double score = ppo.evaluate(rl::Pendulum{}, 100, 77);
                if (score >= -200) {
                    solved_at = train_seconds;
                    solved_steps = st.steps;
                    go_on = false;
                }
                std::printf("  seed %zu: %7zu steps, %6.2f s training, train return %8.1f, eval %8.1f, std %.3f\n", s, st.steps,
                            train_seconds, st.mean_episode_return, score, std::exp(double(ppo.net().log_std.value[0])));
            }
            t0 = std::chrono::steady_clock::now();
            return go_on;
        });
        if (solved_at < 0) std::printf("seed %zu: not solved within %zu steps\n", s, max_steps);
        else std::printf("seed %zu: solved after %zu steps, %.2f s of training\n", s, solved_steps, solved_at);
        std::fflush(stdout);
        times.push_back(solved_at < 0 ? INFINITY : solved_at);
        steps.push_back(solved_at < 0 ? INFINITY : double(solved_steps));
    }
    std::sort(times.begin(), times.end());
    std::sort(steps.begin(), steps.end());
    std::printf("median over %zu seeds: %.2f s of training, %.0f environment steps (RLtools' PPO: about 2 s here)\n", seeds,
                times[times.size() / 2], steps[steps.size() / 2]);
    return 0;
}
