// bench/ppo_pendulum: wall time and environment steps until PPO's deterministic policy scores at
// least -200 on Pendulum-v1 (mean over 100 evaluation episodes), median over 5 seeds.
//
// Evaluation (100 episodes, 20,000 steps) runs every `eval_every` rollouts and is not counted in
// the training time. For scale: RLtools' tuned PPO gets there in about 2 s on this machine.
//   ppo_pendulum_bench [seeds=5] [max_steps=1000000] [threads=1]
#include "bench.hpp"

#include "parallax/rl/pendulum.hpp"
#include "parallax/rl/ppo.hpp"

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

using namespace parallax;

int main(int argc, char** argv)
{
    const std::size_t seeds = argc > 1 ? std::stoul(argv[1]) : 5;
    const std::size_t max_steps = argc > 2 ? std::stoul(argv[2]) : 1'000'000;
    bench::print_machine("ppo_pendulum: PPO on Pendulum-v1 until the deterministic mean return over 100 episodes >= -200");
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
    const std::size_t n_envs = 8;
    std::printf("# config: %zu envs x %zu steps, minibatch %zu, %zu epochs, gamma %.2f, lr %.0e, log_std_init %.1f\n", n_envs,
                cfg.n_steps, cfg.batch_size, cfg.n_epochs, cfg.gamma, cfg.learning_rate, cfg.log_std_init);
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
            if (st.updates % 4 == 0) {
                const double score = ppo.evaluate(rl::Pendulum{}, 100, 77);
                if (score >= -200) {
                    solved_at = train_seconds;
                    solved_steps = st.steps;
                    go_on = false;
                }
                std::printf("  seed %zu: %7zu steps, %6.2f s training, train return %8.1f, eval %8.1f\n", s, st.steps, train_seconds,
                            st.mean_episode_return, score);
            }
            t0 = std::chrono::steady_clock::now();
            return go_on;
        });
        if (solved_at < 0) std::printf("seed %zu: not solved within %zu steps\n", s, max_steps);
        else std::printf("seed %zu: solved after %zu steps, %.2f s of training\n", s, solved_steps, solved_at);
        times.push_back(solved_at < 0 ? INFINITY : solved_at);
        steps.push_back(solved_at < 0 ? INFINITY : double(solved_steps));
    }
    std::sort(times.begin(), times.end());
    std::sort(steps.begin(), steps.end());
    std::printf("median over %zu seeds: %.2f s of training, %.0f environment steps (RLtools' PPO: about 2 s here)\n", seeds,
                times[times.size() / 2], steps[steps.size() / 2]);
    return 0;
}
