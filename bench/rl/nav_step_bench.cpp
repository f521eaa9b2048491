// bench/rl/nav_step: environment steps per second of the whole navigation training loop, per extractor, resolution and schedule.
//
// The loop is NavPpo's: render left (+ right for view synthesis) and simulate N environments, encode,
// act, the auxiliary AdamW steps (one batch of 8 per 8 frames) and every rollout the PPO epochs.
// Each setup runs one warm-up rollout + update, then `rollouts` timed ones; steps/s = environment
// steps / wall time, with the projected time for 1M steps, and the loop's own breakdown (NavStats::
// times, wall time on the calling thread: env = render + dynamics, encode = features, policy = pi
// forward + sampling + the batched V, aux = inline trainer (sync), wait = waiting for the trainer's
// thread (async), ppo = the update's epochs, other = bookkeeping), plus the trainer's busy time.
// The reference in the same run: the synchronous schedule (Decision 19, the loop as it was) beside
// the asynchronous one (Decision 21); and the environments alone under random actions.
// The roofline beside it: the auxiliary step's arithmetic (the CNN's 3x3 convolutions, counted from its
// shapes, forward + both backward products) against the FMA peak measured in the same run
// (bench::peak_gflops), and the trainer's achieved GFLOP/s as a share of one thread's peak.
//   nav_step_bench [threads=0] [resolution=32,64] [n_envs=4] [n_steps=128] [rollouts=2] [paper=0]
#include "bench.hpp"

#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/rl/cnn_feature_encoder.hpp"
#include "parallax/rl/feature_extractor.hpp"
#include "parallax/rl/ground_truth_depth.hpp"
#include "parallax/rl/nav_ppo.hpp"
#include "parallax/sim/nav_env.hpp"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

using namespace parallax;
using rl::AuxTask;

// The 3x3 convolutions' multiply-adds of one image through the CNN (Encoder-Decoder) of SPEC §1.5,
// counted from its shapes: the encoder's ConvBlocks, then the decoder's UpConv + Small_conv ConvBlocks
// (the 1x1 head, BatchNorm, ReLU, pools and AdamW are under 2 % and left out). A training step costs
// 2 * MACs forward and twice that backward (input and weight gradients), less the first layer's unneeded
// input gradient.
struct CnnMacs {
    double encoder = 0, decoder = 0, first_layer = 0;
    CnnMacs(std::size_t size, std::size_t base)
    {
        auto conv = [](std::size_t side, std::size_t in, std::size_t out) { return double(side * side) * 9 * double(in * out); };
        first_layer = conv(size, 3, base);
        std::size_t side = size, in = 3;
        for (std::size_t k = 0; k < 5; ++k) {  // Conv1..Conv5, a max-pool before each but the first
            const std::size_t out = base << k;
            if (k > 0) side /= 2;
            encoder += conv(side, in, out) + conv(side, out, out);
            in = out;
        }
        for (std::size_t k = 4; k > 0; --k) {  // Up5 + Small_conv5 .. Up2 + Small_conv2
            const std::size_t out = base << (k - 1);
            side *= 2;
            decoder += conv(side, in, out) + 2 * conv(side, out, out);
            in = out;
        }
    }
    double train_flops(bool with_decoder) const { return 2 * (3 * (encoder + (with_decoder ? decoder : 0)) - first_layer); }
};

struct Args {
    std::size_t threads = 0, n_envs = 4, n_steps = 128, rollouts = 2;
    std::string resolutions = "32,64";
    bool paper = false;
};

template <class Env, class Extractor>
void time_setup(const char* name, const char* preset, const char* schedule, const Args& a, std::size_t threads, double env_only,
                double peak1)
{
    rl::NavPpoConfig cfg;
    cfg.n_envs = a.n_envs;
    cfg.ppo.n_steps = a.n_steps;
    cfg.ppo.batch_size = 64;
    cfg.ppo.n_epochs = 10;
    cfg.aux_schedule = schedule;
    const bool async = std::strcmp(schedule, "async") == 0 && rl::NavPpo<Env, Extractor>::auxiliary;
    // async: the trainer gets one thread of its own, the rollout the rest (at least one).
    ThreadPool pool(async && threads > 1 ? threads - 1 : threads);
    auto params = sim::NavEnvParams::indoor();
    params.render_right = std::string(name) == "view_synthesis";
    auto agent = std::make_unique<rl::NavPpo<Env, Extractor>>(cfg, params, 1, 1'000'000, &pool);
    agent->rollout([](std::uint64_t) {});  // warm-up: first allocations, caches
    agent->update();
    rl::NavTimes sum;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t r = 0; r < a.rollouts; ++r) {
        agent->rollout([](std::uint64_t) {});
        agent->update();
        const auto& t = agent->stats().times;
        sum.env += t.env, sum.encode += t.encode, sum.policy += t.policy, sum.aux += t.aux, sum.aux_wait += t.aux_wait;
        sum.ppo += t.ppo, sum.bookkeeping += t.bookkeeping, sum.aux_busy += t.aux_busy;
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double sps = double(a.rollouts * a.n_steps * a.n_envs) / s;
    const double tot = sum.total() > 0 ? sum.total() : 1;
    auto pct = [&](double x) { return 100 * x / tot; };
    char aux_rate[32] = "-";
    if constexpr (rl::NavPpo<Env, Extractor>::auxiliary) {
        const double aux_steps = double(a.rollouts * a.n_steps * a.n_envs) / double(cfg.aux.every);
        const double flops = double(cfg.aux.batch) * CnnMacs(Env::image_size, Extractor::net_type::base).train_flops(true);
        const double g = aux_steps * flops / sum.aux_busy * 1e-9;
        std::snprintf(aux_rate, sizeof aux_rate, "%.0f (%.0f %%)", g, 100 * g / peak1);
    }
    std::printf("| %2zu | %-17s | %-5s | %-5s | %5zu | %8.1f | %7.1f h | %4.0f | %4.0f | %4.0f | %4.0f | %4.0f | %4.0f | %4.0f | %6.2f | %5.1f | %s |\n",
                Env::image_size, name, preset, schedule, Extractor::feature_size, sps, 1e6 / sps / 3600, pct(sum.env), pct(sum.encode),
                pct(sum.policy), pct(sum.aux), pct(sum.aux_wait), pct(sum.ppo), pct(sum.bookkeeping), sum.aux_busy / s, env_only / sps, aux_rate);
    std::fflush(stdout);
}

template <class Env, class Extractor>
void both_schedules(const char* name, const char* preset, const Args& a, std::size_t threads, double env_only, double peak1)
{
    time_setup<Env, Extractor>(name, preset, "sync", a, threads, env_only, peak1);
    time_setup<Env, Extractor>(name, preset, "async", a, threads, env_only, peak1);
}

template <class Env>
double env_only_rate(const Args& a, ThreadPool& pool)
{
    std::vector<Env> envs(a.n_envs);
    for (std::size_t e = 0; e < envs.size(); ++e) envs[e].reset(e);
    Rng rng(5);
    const std::size_t steps = 200;
    std::vector<typename Env::Action> act(envs.size());
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t t = 0; t < steps; ++t) {
        for (auto& x : act) x = {rng.uniform(-1.f, 3.f), rng.uniform(-2.f, 2.f), rng.uniform(-1.f, 1.f), rng.uniform(-1.f, 1.f)};
        parallel_for(&pool, envs.size(), [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) {
                envs[i].step(act[i]);
                if (envs[i].done()) envs[i].reset(t * 131 + i);
            }
        });
    }
    return double(steps * envs.size()) / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

template <std::size_t Size>
void at_resolution(const Args& a, std::size_t threads, double peak1, double peak_all)
{
    using Env = sim::NavEnv<sim::Terrain::indoor, Size>;
    using Img = typename Env::image_shape;
    ThreadPool pool(threads);
    const double env_only = env_only_rate<Env>(a, pool);
    std::printf("\n%zux%zu indoor: environments alone (render left+right, dynamics, random actions): %.0f steps/s\n\n", Size, Size, env_only);
    // The arithmetic per environment step: the auxiliary step on `batch` images every `every` frames, and
    // for end-to-end the encoder's forward + backward on every sample of every PPO epoch.
    const rl::AuxTrainerConfig aux;
    const rl::NavPpoConfig nav;
    const CnnMacs macs(Size, 16);
    const double aux_per_step = double(aux.batch) * macs.train_flops(true) / double(aux.every);
    const double e2e_per_step = double(nav.ppo.n_epochs) * macs.train_flops(false);
    auto ceiling = [&](const char* what, double per_step) {
        std::printf("roofline, %s: %.0f MFLOP per environment step; at the measured FP32 peak (%.0f GFLOP/s on 1 thread, %.0f on %zu) "
                    "the loop cannot pass %.0f steps/s on 1 thread or %.0f on %zu, even at 100 %% of peak with the rest of the loop free\n",
                    what, per_step * 1e-6, peak1, peak_all, threads, peak1 * 1e9 / per_step, peak_all * 1e9 / per_step, threads);
    };
    char what[160];
    std::snprintf(what, sizeof what, "auxiliary step (cpu preset, batch %zu = %.2f GFLOP, every %zu frames)", aux.batch,
                  double(aux.batch) * macs.train_flops(true) * 1e-9, aux.every);
    ceiling(what, aux_per_step);
    std::snprintf(what, sizeof what, "end-to-end (the encoder's forward + backward per sample, %zu PPO epochs)", nav.ppo.n_epochs);
    ceiling(what, e2e_per_step);
    std::printf("\n");
    std::printf("| px | extractor | preset | schedule | features | steps/s | 1M steps | env %% | encode %% | policy %% | aux %% | wait %% | ppo %% | "
                "other %% | aux busy / wall | env-only / loop | aux GFLOP/s (%% of 1-thread peak) |\n"
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    using Net = CnnEncoderDecoder<Img, 16>;
    time_setup<Env, rl::GroundTruthDepth<Img>>("ground_truth_depth", "-", "sync", a, threads, env_only, peak1);
    time_setup<Env, rl::CnnFeatureEncoder<Img, 16>>("none (end-to-end)", "cpu", "sync", a, threads, env_only, peak1);
    both_schedules<Env, rl::AuxFeatureExtractor<Net, AuxTask::autoencoder>>("autoencoder", "cpu", a, threads, env_only, peak1);
    both_schedules<Env, rl::AuxFeatureExtractor<Net, AuxTask::view_synthesis>>("view_synthesis", "cpu", a, threads, env_only, peak1);
    both_schedules<Env, rl::AuxFeatureExtractor<Net, AuxTask::depth_output>>("depth_output", "cpu", a, threads, env_only, peak1);
    both_schedules<Env, rl::AuxFeatureExtractor<Net, AuxTask::depth_bottleneck>>("depth_bottleneck", "cpu", a, threads, env_only, peak1);
    if (a.paper)
        both_schedules<Env, rl::AuxFeatureExtractor<CnnEncoderDecoder<Img, 56>, AuxTask::view_synthesis>>("view_synthesis", "paper", a, threads,
                                                                                                          env_only, peak1);
}

int main(int argc, char** argv)
{
    bench::help(argc, argv, "nav_step_bench: environment steps/s of the navigation training loop per extractor, sync vs async auxiliary schedule, with its breakdown.\n"
                            "usage: nav_step_bench [threads=0 (all)] [resolutions=32,64] [n_envs=4] [n_steps=128] [rollouts=2] [paper=0]\n"
                            "       nav_step_bench 2 32 4 128 2\n");
    Args a;
    if (argc > 1) a.threads = std::stoul(argv[1]);
    if (argc > 2) a.resolutions = argv[2];
    if (argc > 3) a.n_envs = std::stoul(argv[3]);
    if (argc > 4) a.n_steps = std::stoul(argv[4]);
    if (argc > 5) a.rollouts = std::stoul(argv[5]);
    if (argc > 6) a.paper = std::stoul(argv[6]) != 0;
    const std::size_t threads = a.threads ? a.threads : default_thread_count();
    bench::print_machine("nav_step: environment steps/s of the full training loop (env, render, policy, auxiliary and PPO updates)");
    std::printf("# %zu threads (async: the auxiliary trainer 1 of them), %zu envs x %zu steps per rollout, minibatch 64, 10 epochs, "
                "%zu timed rollouts after one warm-up; CNN (Encoder-Decoder) nets, indoor; load %s\n",
                threads, a.n_envs, a.n_steps, a.rollouts, bench::load_average().c_str());
    const double peak1 = bench::peak_gflops(1), peak_all = bench::peak_gflops(unsigned(threads));
    if (a.resolutions.find("32") != std::string::npos) at_resolution<32>(a, threads, peak1, peak_all);
    if (a.resolutions.find("64") != std::string::npos) at_resolution<64>(a, threads, peak1, peak_all);
    return 0;
}
