// bench/dist: strong scaling of data-parallel training over MPI ranks (dist::data_parallel).
// View synthesis (vision::ViewSynthesisTrainer::distribute): one global batch of 8 at 64x64, CPU
// presets of the CNN and Swin encoder-decoders, timed per step on R ranks of 1 thread each against one
// process with 1 thread and with R threads (run on rank 0 alone while the others wait), with the
// gradient all-reduce's share of the step, the bytes each rank moves per step, and an estimate of
// weak scaling to 8, 64 and 512 ranks on 10 and 100 Gbit/s links (communication not overlapped with
// compute; latency 5 us per message, 2 (R - 1) messages per all-reduce piece).
// Navigation (rl::NavPpo::distribute, 32x32 indoor, 4 environments in all, rollouts of 128 vector steps
// + the PPO update): environment steps per second of one process (1 thread, and with the view-synthesis
// trainer on a thread of its own: the asynchronous schedule) against R ranks of 1 thread with 4 / R
// environments each, for the privileged ground-truth-depth agent (no auxiliary net: rendering,
// simulation and PPO) and the view-synthesis agent (the auxiliary step split across the ranks).
//   mpirun -np 2 build/bench/data_parallel_bench          # 2 ranks; -np 1 measures one process only
//   mpirun -np 2 build/bench/data_parallel_bench 20       # steps per timed run (default 12)
#include "bench.hpp"

#include "parallax/dist/mpi.hpp"
#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/nets/swin_encoder_decoder.hpp"
#include "parallax/rl/feature_extractor.hpp"
#include "parallax/rl/ground_truth_depth.hpp"
#include "parallax/rl/nav_ppo.hpp"
#include "parallax/sim/nav_env.hpp"
#include "parallax/vision/view_synthesis_trainer.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <span>
#include <string>
#include <vector>

using namespace parallax;
using Image = Shape<64, 64, 3>;

namespace {

// Random in-memory pairs with a loader's API: the bench times training, not PNG decoding.
struct RandomPairs {
    Tensor<Image> left, right;
    explicit RandomPairs(std::size_t n) : left(n), right(n)
    {
        Rng rng(1);
        fill_uniform(left, rng, 0.f, 1.f);
        fill_uniform(right, rng, 0.f, 1.f);
    }
    std::size_t size() const { return left.batch(); }
    void load_batch(std::span<const std::size_t> ks, Tensor<Image>& l, Tensor<Image>& r, ThreadPool*) const
    {
        l.resize(ks.size()), r.resize(ks.size());
        for (std::size_t b = 0; b < ks.size(); ++b) {
            std::copy_n(left.sample(ks[b]), Image::size, l.sample(b));
            std::copy_n(right.sample(ks[b]), Image::size, r.sample(b));
        }
    }
};

double now()
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Timing {
    double step = 0, reduce = 0;  // seconds per step: the median run's, and its all-reduce part
};

// Median over 5 runs of `steps` steps (after one untimed run) of the seconds per step; `group` empty:
// one process with `threads` threads.
template <class Net>
Timing time_steps(const RandomPairs& data, std::size_t steps, std::size_t threads, const DataParallel* group)
{
    auto net = std::make_unique<Net>();
    Rng init(1);
    net->init(init);
    vision::ViewSynthesisTrainOptions o;
    o.batch = 8, o.epochs = 1000, o.warmup_epochs = 1;
    ThreadPool pool(threads);
    vision::ViewSynthesisTrainer trainer(*net, o, data.size(), 1, &pool);
    double in_reduce = 0;
    if (group) {
        DataParallel timed = *group;
        timed.sum = [&, sum = group->sum](float* d, std::size_t n) {
            const double a = now();
            sum(d, n);
            in_reduce += now() - a;
        };
        trainer.distribute(timed);
    }
    std::vector<Timing> runs;
    for (int run = 0; run < 6; ++run) {
        in_reduce = 0;
        const double a = now();
        for (std::size_t s = 0; s < steps; ++s) trainer.train_step(data);
        if (run > 0) runs.push_back({(now() - a) / double(steps), in_reduce / double(steps)});
    }
    std::sort(runs.begin(), runs.end(), [](const Timing& x, const Timing& y) { return x.step < y.step; });
    return runs[runs.size() / 2];
}

template <class Net>
void row(const char* name, const dist::Communicator& world, const RandomPairs& data, std::size_t steps)
{
    const int ranks = world.size();
    Timing one, threaded;
    if (world.root()) {  // one process alone, the other ranks waiting in the barrier below
        one = time_steps<Net>(data, steps, 1, nullptr);
        if (ranks > 1) threaded = time_steps<Net>(data, steps, std::size_t(ranks), nullptr);
    }
    world.barrier();
    const DataParallel group = dist::data_parallel(world);
    const Timing dp = ranks > 1 ? time_steps<Net>(data, steps, 1, &group) : one;
    if (!world.root()) return;
    Net probe;
    const double params = double(parameter_count(probe)), bytes = 2.0 * double(ranks - 1) / double(ranks) * params * 4;
    std::printf("%-22s %10.0f %9.1f", name, params, one.step * 1e3);
    if (ranks > 1)
        std::printf(" %9.1f %9.1f %7.2fx %6.0f%% %8.2f %5.1f%% %8.2f", threaded.step * 1e3, dp.step * 1e3, one.step / dp.step,
                    100 * one.step / dp.step / ranks, dp.reduce * 1e3, 100 * dp.reduce / dp.step, bytes / 1e6);
    std::printf("\n");
    // Weak scaling estimate: every rank keeps a share of b pairs (compute: the one-process step's per-pair
    // time x b), the all-reduce moves 2 (R - 1) / R x 4 bytes x parameters per rank, no overlap.
    for (const double gbit : {10.0, 100.0})
        for (const int r : {8, 64, 512}) {
            const double compute = one.step / 8 * 4;  // b = 4 pairs per rank
            const double comm = 2.0 * double(r - 1) / double(r) * params * 4 / (gbit * 1e9 / 8) + 2.0 * double(r - 1) * 5e-6;
            std::printf("#   estimate %-14s %3d ranks, %5.0f Gbit/s, 4 pairs per rank: compute %7.1f ms, all-reduce %7.1f ms, efficiency %3.0f%%\n",
                        name, r, gbit, compute * 1e3, comm * 1e3, 100 * compute / (compute + comm));
        }
}

// Environment steps per second of 2 timed rollouts + updates (after one untimed) with `envs` environments
// on this process; `group` null: alone.
template <class Extractor>
double nav_steps_per_second(std::size_t envs, const char* schedule, const DataParallel* group)
{
    using Env = sim::NavEnv<sim::Terrain::indoor, 32>;
    rl::NavPpoConfig cfg;
    cfg.n_envs = envs;
    cfg.ppo.n_steps = 128;
    cfg.aux_schedule = schedule;
    ThreadPool pool(1);
    auto params = sim::NavEnvParams::indoor();
    params.render_right = rl::NavPpo<Env, Extractor>::auxiliary;
    auto agent = std::make_unique<rl::NavPpo<Env, Extractor>>(cfg, params, 1, 1'000'000, &pool);
    if (group) agent->distribute(*group, *group);  // sync schedule: the trainer runs on this thread, one group serves both
    agent->rollout([](std::uint64_t) {});
    agent->update();
    const double a = now();
    for (int r = 0; r < 2; ++r) agent->rollout([](std::uint64_t) {}), agent->update();
    return double(2 * cfg.ppo.n_steps * agent->global_envs()) / (now() - a);
}

template <class Extractor>
void nav_row(const char* name, const dist::Communicator& world)
{
    const int ranks = world.size();
    double one = 0, async = 0;
    if (world.root()) {
        one = nav_steps_per_second<Extractor>(4, "sync", nullptr);
        if (rl::NavPpo<sim::NavEnv<sim::Terrain::indoor, 32>, Extractor>::auxiliary) async = nav_steps_per_second<Extractor>(4, "async", nullptr);
    }
    world.barrier();
    const DataParallel group = dist::data_parallel(world);
    const double dp = ranks > 1 && 4 % ranks == 0 ? nav_steps_per_second<Extractor>(std::size_t(4 / ranks), "sync", &group) : one;
    if (!world.root()) return;
    char a[32] = "-";
    if (async > 0) std::snprintf(a, sizeof a, "%.0f", async);
    std::printf("%-22s %12.0f %14s %14.0f %8.2fx\n", name, one, a, dp, dp / one);
}

}  // namespace

int main(int argc, char** argv)
{
    bench::help(argc, argv,
                "data_parallel_bench: data-parallel view-synthesis training steps (global batch 8, 64x64, CNN and Swin\n"
                "encoder-decoder CPU presets) on the mpirun ranks (1 thread each) against one process with 1 and with R threads,\n"
                "the gradient all-reduce's share, bytes per rank per step, and a weak-scaling estimate for 8-512 ranks; then\n"
                "data-parallel navigation (32x32, 4 environments in all) in environment steps/s against one process.\n"
                "usage: mpirun -np R data_parallel_bench [steps per timed run, default 12]\n"
                "       mpirun -np 2 data_parallel_bench\n");
    dist::Environment env(argc, argv);
    const dist::Communicator world;
    return dist::run_ranks(world, [&] {
        const std::size_t steps = argc > 1 ? std::size_t(std::atoi(argv[1])) : 12;
        PARALLAX_ASSERT(steps > 0, "data_parallel_bench: STEPS must be > 0");
        const RandomPairs data(64);
        if (world.root()) {
            bench::print_machine("data-parallel view-synthesis training steps (64x64, global batch 8, AdamW), dist/mpi.hpp");
            std::printf("# %d MPI ranks x 1 thread; one process measured on rank 0 alone; medians of 5 runs of %zu steps; load %s\n",
                        world.size(), steps, bench::load_average().c_str());
            std::printf("%-22s %10s %9s", "net", "params", "1x1 ms");
            if (world.size() > 1)
                std::printf(" %9s %9s %8s %7s %8s %6s %8s", ("1x" + std::to_string(world.size()) + "thr ms").c_str(),
                            (std::to_string(world.size()) + " ranks ms").c_str(), "speedup", "eff", "reduce", "share", "MB/rank");
            std::printf("\n");
        }
        row<CnnEncoderDecoderCpu<Image>>("cnn_ed (cpu preset)", world, data, steps);
        row<SwinEncoderDecoderCpu<Image>>("swin_ed (cpu preset)", world, data, steps);
        if (world.root())
            std::printf("\n# navigation, 32x32 indoor, 4 environments in all, environment steps/s (rollouts of 128 steps + PPO update)\n"
                        "%-22s %12s %14s %14s %9s\n", "agent", "1 proc 1 thr", "1 proc async", (std::to_string(world.size()) + " ranks sync").c_str(),
                        "speedup");
        nav_row<rl::GroundTruthDepth<Shape<32, 32, 3>>>("ground_truth_depth", world);
        nav_row<rl::AuxFeatureExtractor<CnnEncoderDecoderCpu<Shape<32, 32, 3>>, rl::AuxTask::view_synthesis>>("view_synthesis", world);
    });
}
