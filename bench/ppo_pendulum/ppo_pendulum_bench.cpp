// bench/ppo_pendulum: training time and environment steps until PPO's deterministic policy scores
// at least -200 on Pendulum-v1 (mean over 100 evaluation episodes), median over seeds 1000..1004.
//
// Config: 8 envs x 256 steps, minibatch 64, 5 epochs, gamma 0.95, lambda 0.95, clip 0.2, lr 2e-3
// (AdamW, no weight decay), log_std_init 1, rewards scaled as VecNormalize(norm_reward=True); no
// observation normalisation, 64-64 tanh MLPs (SB3's MlpPolicy). The large initial std and the
// reward scaling stand in for the gSDE exploration of rl-zoo's Pendulum settings: unscaled returns
// near -100 make the value loss dominate the shared 0.5 gradient-norm clip, which starves the policy
// for the first ~100k steps. The policy is evaluated after every rollout (2,048 steps); evaluation
// is not counted. Measured (AMD EPYC, AVX-512, gcc 12, one thread, load average 4.4 on 2 cores, 3
// runs): seeds 1000..1004 solve after 16384, 14336, 16384, 16384, 14336 steps; median 16,384
// steps and 0.09 s of training (wall and thread CPU time alike; when the machine is busier the wall
// time reaches twice the CPU time); 50 seeds (1000..1049) all solve within 22.5k steps. RLtools'
// tuned PPO takes about 2 s of training here.
// Any PpoConfig field, n_envs and eval_every can be overridden as key=value.
//   ppo_pendulum_bench [seeds=5] [max_steps=400000] [key=value ...]
#include "bench.hpp"

#include "parallax/rl/pendulum.hpp"
#include "parallax/rl/ppo.hpp"

#include <chrono>
#include <cstdio>
#include <ctime>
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

// The CPU time of this thread: what the training cost, whatever else the machine runs.
double thread_cpu_seconds()
{
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv)
{
    bench::help(argc, argv, "ppo_pendulum_bench: training time and environment steps until PPO's deterministic policy scores at least -200 on Pendulum-v1, median over seeds. Any PpoConfig field, n_envs and eval_every can be overridden as key=value.\nusage: ppo_pendulum_bench [seeds=5] [max_steps=400000] [key=value ...]\n");
    std::size_t seeds = 5, max_steps = 400'000, n_envs = 8, eval_every = 1;
    rl::PpoConfig cfg;
    cfg.n_steps = 256;
    cfg.batch_size = 64;
    cfg.n_epochs = 5;
    cfg.gamma = 0.95;
    cfg.gae_lambda = 0.95;
    cfg.learning_rate = 2e-3;
    cfg.weight_decay = 0.0;
    cfg.log_std_init = 1.0;
    cfg.normalize_rewards = true;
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
    if (seeds == 0 || eval_every == 0) {
        std::fprintf(stderr, "ppo_pendulum_bench: seeds and eval_every must be > 0\n");
        return 2;
    }
    bench::print_machine("ppo_pendulum: PPO on Pendulum-v1 until the deterministic mean return over 100 episodes >= -200");
    std::printf("# config: %zu envs x %zu steps, minibatch %zu, %zu epochs, gamma %.3g, lambda %.3g, clip %.2g, lr %.3g, "
                "log_std_init %.3g, normalize_rewards %d, normalize_observations %d; evaluation after every %zu rollouts\n",
                n_envs, cfg.n_steps, cfg.batch_size, cfg.n_epochs, cfg.gamma, cfg.gae_lambda, cfg.clip_range, cfg.learning_rate,
                cfg.log_std_init, int(cfg.normalize_rewards), int(cfg.normalize_observations), eval_every);
    std::vector<double> wall, cpu, steps;
    std::size_t unsolved = 0;
    for (std::size_t s = 0; s < seeds; ++s) {
        const std::uint64_t seed = 1000 + s;
        rl::Ppo<3, 1> ppo(cfg, seed);
        std::vector<rl::Pendulum> envs(n_envs);
        double train_wall = 0, train_cpu = 0, score = NAN;
        bool solved = false;
        auto t0 = std::chrono::steady_clock::now();
        double c0 = thread_cpu_seconds();
        ppo.learn(envs, max_steps, [&](const rl::PpoStats& st) {
            train_wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            train_cpu += thread_cpu_seconds() - c0;
            if (st.updates % eval_every == 0) {
                score = ppo.evaluate(rl::Pendulum{}, 100, 77);
                solved = score >= -200;
            }
            t0 = std::chrono::steady_clock::now();
            c0 = thread_cpu_seconds();
            return !solved;
        });
        const std::size_t used = ppo.stats().steps;
        if (solved) {
            std::printf("seed %llu: solved after %7zu steps, %.3f s wall, %.3f s CPU of training (eval %.1f)\n",
                        static_cast<unsigned long long>(seed), used, train_wall, train_cpu, score);
            wall.push_back(train_wall);
            cpu.push_back(train_cpu);
            steps.push_back(double(used));
        } else {
            std::printf("seed %llu: not solved within %zu steps (last eval %.1f)\n", static_cast<unsigned long long>(seed), used,
                        score);
            wall.push_back(INFINITY);
            cpu.push_back(INFINITY);
            steps.push_back(INFINITY);
            ++unsolved;
        }
        std::fflush(stdout);
    }
    std::printf("median over %zu seeds (%zu unsolved): %.0f environment steps, %.3f s wall, %.3f s CPU of training "
                "(RLtools' PPO: about 2 s)\n",
                seeds, unsolved, median(steps), median(wall), median(cpu));
    return 0;
}
