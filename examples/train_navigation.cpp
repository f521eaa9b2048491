// examples/train_navigation.cpp: PPO drone navigation with an auxiliary-task feature extractor (thesis §IV, SPEC Decisions 15-20).
//
// Trains one setup (extractor, architecture, preset, stereo rig, resolution, terrain) for several
// seeds, evaluating every eval_every steps on fixed maps, and writes <out>/report.{json,md},
// progress.png (Figs. 6/9/11), top_view.png (Fig. 8) and per seed log.jsonl and checkpoint.bin
// (a re-run with the same --out resumes exactly). The embedded default is a small CPU-scale run;
// the thesis scale is --steps=1000000 --seeds=[1,2,3,4] --agent.n_envs=1 --agent.ppo.n_steps=2048.
//   train_navigation --extractor=autoencoder --steps=20000 --out=results/ae
//   train_navigation --config thesis.json --terrain=outdoor
// Compiled setups: every extractor on the CNN (Encoder-Decoder) and view synthesis on all four nets
// at the CPU preset, 64x64 indoor; view synthesis with the CNN (Encoder-Decoder) outdoors, at 32x32
// and at the paper preset. Build with -DPARALLAX_NAV_ALL=1 for every combination (long compile).
// Under mpirun (built with MPI) the ranks train one agent data-parallel: each steps agent.n_envs
// environments and all run the same PPO update on the gathered rollout (rl/nav_ppo.hpp), the same
// numbers as one process with ranks x n_envs environments (auxiliary extractors: up to the order of
// their gradient sums and BatchNorm's per-rank statistics); rank 0 evaluates and writes.
//   mpirun -np 2 train_navigation --extractor=view_synthesis --agent.n_envs=2 --threads=2
#include "cli.hpp"
#include "nav_run.hpp"

#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/nets/cnn_unet.hpp"
#include "parallax/nets/swin_encoder_decoder.hpp"
#include "parallax/nets/swin_unet.hpp"
#include "parallax/rl/cnn_feature_encoder.hpp"
#include "parallax/rl/feature_extractor.hpp"
#if PARALLAX_EXAMPLES_MPI
#include "parallax/dist/mpi.hpp"
#endif

#include <cstdio>

using namespace parallax;
using rl::AuxTask;

#ifndef PARALLAX_NAV_ALL
#define PARALLAX_NAV_ALL 0
#endif

constexpr const char* embedded_config = R"({
  "steps": 20000, "seeds": [1, 2], "eval_every": 5000, "eval_episodes": 5, "final_episodes": 10, "checkpoint_every": 4,
  "agent": {"n_envs": 4, "ppo": {"n_steps": 256, "batch_size": 64, "n_epochs": 10}}
})";

namespace {
void print(const std::string& s)
{
    std::fputs(s.c_str(), stdout);
    std::fflush(stdout);
}

template <class Env, class Net, AuxTask Task>
bool run_one(const nav_run::RunConfig& cfg, const nav_run::Ranks& group)
{
    nav_run::run<Env, rl::AuxFeatureExtractor<Net, Task>>(cfg, print, group);
    return true;
}

// One net, every task (all = false: view synthesis only, plus every task on the CNN ED when tasks = true).
template <class Env, class Net, bool AllTasks>
bool run_net(const nav_run::RunConfig& cfg, AuxTask task, const nav_run::Ranks& group)
{
    if (task == AuxTask::view_synthesis) return run_one<Env, Net, AuxTask::view_synthesis>(cfg, group);
    if constexpr (AllTasks) {
        if (task == AuxTask::autoencoder) return run_one<Env, Net, AuxTask::autoencoder>(cfg, group);
        if (task == AuxTask::depth_output) return run_one<Env, Net, AuxTask::depth_output>(cfg, group);
        if (task == AuxTask::depth_bottleneck) return run_one<Env, Net, AuxTask::depth_bottleneck>(cfg, group);
    }
    return false;
}

template <class Env, std::size_t Base, bool AllTasks, bool AllNets>
bool run_env(const nav_run::RunConfig& cfg, const nav_run::Ranks& group)
{
    using Img = typename Env::image_shape;
    const AuxTask task = rl::aux_task_from_name(cfg.extractor);
    if (task == AuxTask::none) {
        if constexpr (AllTasks) {
            nav_run::run<Env, rl::CnnFeatureEncoder<Img, Base>>(cfg, print, group);
            return true;
        }
        return false;
    }
    constexpr std::size_t embed = Base == 16 ? 32 : 96;
    using SwinHeads = std::conditional_t<Base == 16, Heads<1, 2, 4, 8>, Heads<3, 6, 12, 24>>;
    constexpr std::size_t window = parallax::detail::default_swin_window(Img::dim(0), Img::dim(1), 2);
    if (cfg.architecture == "cnn_ed") return run_net<Env, CnnEncoderDecoder<Img, Base>, AllTasks>(cfg, task, group);
    if constexpr (AllNets) {
        if (cfg.architecture == "cnn_unet") return run_net<Env, CnnUNet<Img, Base>, PARALLAX_NAV_ALL>(cfg, task, group);
        if (cfg.architecture == "swin_ed")
            return run_net<Env, SwinEncoderDecoder<Img, embed, window, 2, Depths<2, 2, 2, 2>, SwinHeads>, PARALLAX_NAV_ALL>(cfg, task, group);
        if (cfg.architecture == "swin_unet")
            return run_net<Env, SwinUNet<Img, embed, window, 2, Depths<2, 2, 2, 2>, SwinHeads>, PARALLAX_NAV_ALL>(cfg, task, group);
    }
    return false;
}

bool dispatch(const nav_run::RunConfig& cfg, const nav_run::Ranks& group)
{
    using sim::NavEnv;
    using sim::Terrain;
    const bool cpu = cfg.preset == "cpu", indoor = cfg.terrain == "indoor";
    PARALLAX_ASSERT(cpu || cfg.preset == "paper", "train_navigation: --preset must be cpu or paper");
    PARALLAX_ASSERT(indoor || cfg.terrain == "outdoor", "train_navigation: --terrain must be indoor or outdoor");
    PARALLAX_ASSERT(cfg.resolution == 64 || cfg.resolution == 32, "train_navigation: --resolution must be 64 or 32");
    if (cpu && indoor && cfg.resolution == 64) return run_env<NavEnv<Terrain::indoor, 64>, 16, true, true>(cfg, group);
    if (cpu && !indoor && cfg.resolution == 64) return run_env<NavEnv<Terrain::outdoor, 64>, 16, PARALLAX_NAV_ALL, PARALLAX_NAV_ALL>(cfg, group);
    if (cpu && indoor && cfg.resolution == 32) return run_env<NavEnv<Terrain::indoor, 32>, 16, PARALLAX_NAV_ALL, PARALLAX_NAV_ALL>(cfg, group);
    if (!cpu && indoor && cfg.resolution == 64) return run_env<NavEnv<Terrain::indoor, 64>, 56, PARALLAX_NAV_ALL, PARALLAX_NAV_ALL>(cfg, group);
#if PARALLAX_NAV_ALL
    if (cpu && !indoor && cfg.resolution == 32) return run_env<NavEnv<Terrain::outdoor, 32>, 16, true, true>(cfg, group);
    if (!cpu && !indoor && cfg.resolution == 64) return run_env<NavEnv<Terrain::outdoor, 64>, 56, true, true>(cfg, group);
#endif
    return false;
}
}  // namespace

int train(int argc, char** argv, const nav_run::Ranks& group)
{
    auto cfg = io::config_from_string<nav_run::RunConfig>(embedded_config);
    const auto args = cli::parse(cfg, argc, argv,
                                 {"train_navigation",
                                  "PPO drone navigation with an auxiliary-task feature extractor (thesis §IV). Trains one setup\n"
                                  "(extractor, architecture, preset, rig, resolution, terrain) for several seeds, evaluating every\n"
                                  "eval_every steps on fixed maps; writes <out>/report.{json,md}, progress.png, top_view.png, reward.png,\n"
                                  "aux_loss.png (each also .svg) and per seed log.jsonl and checkpoint.bin (a re-run resumes).",
                                  "train_navigation --extractor=autoencoder --steps=20000 --out=results/ae\n"
                                  "train_navigation --steps=1000000 --seeds=[1,2,3,4] --agent.n_envs=1 --agent.ppo.n_steps=2048\n"
                                  "mpirun -np 2 train_navigation --agent.n_envs=2 --threads=2   # data-parallel"});
    if (args.quiet) cfg.progress = false;
    if (!dispatch(cfg, group)) {
        std::fprintf(stderr, "train_navigation: the setup '%s' is not compiled into this build; rebuild with -DPARALLAX_NAV_ALL=1 "
                             "(see the header comment for the default set)\n", cfg.label().c_str());
        return 2;
    }
    return 0;
}

int main(int argc, char** argv)
{
    return cli::run(
        "train_navigation", argc, argv,
        [&]([[maybe_unused]] const cli::World* world) {
#if PARALLAX_EXAMPLES_MPI
            if (world) {  // the asynchronous auxiliary trainer's thread runs its collectives on a communicator of its own
                const dist::Communicator aux = world->duplicate();
                return train(argc, argv, {cli::data_parallel(world), cli::data_parallel(&aux)});
            }
#endif
            return train(argc, argv, {});
        },
        cli::MpiThreads::multiple);
}
