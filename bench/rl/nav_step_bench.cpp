// bench/rl/nav_step: environment steps per second of the whole navigation training loop, per extractor and preset.
//
// The loop is NavPpo's: render left (+ right for view synthesis) and simulate N environments, encode,
// act, auxiliary AdamW steps every 8 frames, and every rollout the PPO epochs. Each setup runs one
// warm-up rollout+update, then `rollouts` timed ones; steps/s = environment steps / wall time, with the
// projected time for 1M steps (the thesis's run length). Baseline in the same run: the environments
// alone under random actions (render + dynamics), the ceiling of any agent on this machine.
//   nav_step_bench [threads=0] [n_envs=4] [n_steps=64] [rollouts=1] [paper=1]
#include "bench.hpp"

#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/rl/cnn_feature_encoder.hpp"
#include "parallax/rl/feature_extractor.hpp"
#include "parallax/rl/nav_ppo.hpp"
#include "parallax/sim/nav_env.hpp"

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

using namespace parallax;
using rl::AuxTask;
using Env = sim::IndoorNavEnv;
using Img = Env::image_shape;

struct Args {
    std::size_t threads = 0, n_envs = 4, n_steps = 64, rollouts = 1;
    bool paper = true;
};

template <class Extractor>
void time_setup(const char* name, const char* preset, const Args& a, ThreadPool& pool, double env_only)
{
    rl::NavPpoConfig cfg;
    cfg.n_envs = a.n_envs;
    cfg.ppo.n_steps = a.n_steps;
    cfg.ppo.batch_size = 64;
    cfg.ppo.n_epochs = 10;
    auto params = sim::NavEnvParams::indoor();
    params.render_right = std::string(name) == "view_synthesis";
    auto agent = std::make_unique<rl::NavPpo<Env, Extractor>>(cfg, params, 1, 1'000'000, &pool);
    auto once = [&] {
        agent->rollout([](std::uint64_t) {});
        agent->update();
    };
    once();  // warm-up: first allocations, caches
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t r = 0; r < a.rollouts; ++r) once();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double sps = double(a.rollouts * a.n_steps * a.n_envs) / s;
    std::printf("| %-16s | %-5s | %7zu | %9.1f | %8.2f | %8.1f h |\n", name, preset, Extractor::feature_size, sps, env_only / sps,
                1e6 / sps / 3600);
    std::fflush(stdout);
}

template <std::size_t Base>
void all_extractors(const char* preset, const Args& a, ThreadPool& pool, double env_only)
{
    using Net = CnnEncoderDecoder<Img, Base>;
    time_setup<rl::CnnFeatureEncoder<Img, Base>>("none (end-to-end)", preset, a, pool, env_only);
    time_setup<rl::AuxFeatureExtractor<Net, AuxTask::autoencoder>>("autoencoder", preset, a, pool, env_only);
    time_setup<rl::AuxFeatureExtractor<Net, AuxTask::view_synthesis>>("view_synthesis", preset, a, pool, env_only);
    time_setup<rl::AuxFeatureExtractor<Net, AuxTask::depth_output>>("depth_output", preset, a, pool, env_only);
    time_setup<rl::AuxFeatureExtractor<Net, AuxTask::depth_bottleneck>>("depth_bottleneck", preset, a, pool, env_only);
}

int main(int argc, char** argv)
{
    Args a;
    if (argc > 1) a.threads = std::stoul(argv[1]);
    if (argc > 2) a.n_envs = std::stoul(argv[2]);
    if (argc > 3) a.n_steps = std::stoul(argv[3]);
    if (argc > 4) a.rollouts = std::stoul(argv[4]);
    if (argc > 5) a.paper = std::stoul(argv[5]) != 0;
    ThreadPool pool(a.threads ? a.threads : default_thread_count());
    bench::print_machine("nav_step: environment steps/s of the full training loop (env, render, policy, auxiliary and PPO updates)");
    std::printf("# %zu threads, %zu envs x %zu steps per rollout, minibatch 64, 10 epochs, %zu timed rollout(s); CNN (Encoder-Decoder) nets, 64x64 indoor\n",
                pool.size(), a.n_envs, a.n_steps, a.rollouts);

    // Baseline: the environments alone (left and right rendered), random actions, stepped in parallel.
    std::vector<Env> envs(a.n_envs);
    for (std::size_t e = 0; e < envs.size(); ++e) envs[e].reset(e);
    Rng rng(5);
    const std::size_t steps = 200;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t t = 0; t < steps; ++t) {
        std::vector<Env::Action> act(envs.size());
        for (auto& x : act) x = {rng.uniform(-1.f, 3.f), rng.uniform(-2.f, 2.f), rng.uniform(-1.f, 1.f), rng.uniform(-1.f, 1.f)};
        parallel_for(&pool, envs.size(), [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) {
                envs[i].step(act[i]);
                if (envs[i].done()) envs[i].reset(t * 131 + i);
            }
        });
    }
    const double env_only = double(steps * envs.size()) / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("baseline: environments alone (render left+right, dynamics, random actions): %.0f steps/s\n\n", env_only);
    std::printf("| extractor        | preset | features | steps/s | env-only / loop | 1M steps |\n|---|---|---|---|---|---|\n");
    all_extractors<16>("cpu", a, pool, env_only);
    if (a.paper) all_extractors<56>("paper", a, pool, env_only);
    return 0;
}
