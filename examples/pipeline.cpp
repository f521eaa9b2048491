// examples/pipeline.cpp: the main job (README quick start, `bash scripts/main.sh`): the thesis's navigation experiment at an embedded small scale.
//
// Renders the indoor world (a stereo pair and its depth from the first evaluation map), trains PPO for
// a few minutes with the CNN (Encoder-Decoder) view-synthesis auxiliary task (SPEC Decisions 15-20,
// CPU preset), evaluates the agent deterministically on fixed maps, with image and navigation features
// masked (Tables IV and VIII), and writes results/pipeline/{report.json, report.md, progress.png,
// top_view.png, stereo.png, seed_1/log.jsonl, seed_1/checkpoint.bin}. A re-run resumes from the
// checkpoint (delete results/pipeline to start afresh). The thesis scale is examples/train_navigation.
//   pipeline                              embedded default configuration
//   pipeline --steps=40000 --seeds=[1,2]  overrides;  pipeline --config my.json
#include "cli.hpp"
#include "nav_run.hpp"

#include "parallax/io/image_grid.hpp"
#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/rl/feature_extractor.hpp"

#include <cstdio>

using namespace parallax;

constexpr const char* embedded_config = R"({
  "extractor": "view_synthesis", "architecture": "cnn_ed", "preset": "cpu", "terrain": "indoor", "resolution": 64,
  "steps": 6144, "seeds": [1], "eval_every": 2048, "eval_episodes": 3, "final_episodes": 5, "checkpoint_every": 2,
  "out": "results/pipeline",
  "agent": {"n_envs": 4, "ppo": {"n_steps": 256, "batch_size": 64, "n_epochs": 10}}
})";

constexpr const char* about =
    "the main job: the thesis's navigation experiment at a small embedded scale. Renders the indoor world,\n"
    "trains PPO with the CNN (Encoder-Decoder) view-synthesis auxiliary task (CPU preset, 4 envs, 6k steps),\n"
    "evaluates on fixed maps (also with features masked) and writes <out>/{report.json, report.md, progress.png,\n"
    "top_view.png, stereo.png, reward.png, aux_loss.png (each figure also .svg), seed_N/log.jsonl, seed_N/checkpoint.bin}.\n"
    "A re-run resumes from the checkpoint; other setups and the thesis scale: train_navigation.";

using Env = sim::IndoorNavEnv;
using Extractor = rl::AuxFeatureExtractor<CnnEncoderDecoderCpu<Env::image_shape>, rl::AuxTask::view_synthesis>;

// Left | right | depth of the first evaluation map's first frame: what the auxiliary task learns from.
void write_stereo(const nav_run::RunConfig& cfg)
{
    auto p = cfg.env;
    p.evaluation = true;
    p.baseline = cfg.baseline;
    Env env(p);
    env.reset(Rng(cfg.eval_seed).split(0));
    const std::size_t s = Env::image_size;
    io::Image8 left{s, s, 3, std::vector<std::uint8_t>(s * s * 3)}, right = left, depth{s, s, 1, std::vector<std::uint8_t>(s * s)};
    for (std::size_t y = 0; y < s; ++y)
        for (std::size_t x = 0; x < s; ++x) {
            for (std::size_t k = 0; k < 3; ++k) {
                left.at(y, x, k) = env.left_frame().pixel(int(x), int(y))[k];
                right.at(y, x, k) = env.right_frame().pixel(int(x), int(y))[k];
            }
            const float d = env.left_frame().depth_at(int(x), int(y));
            depth.at(y, x, 0) = std::uint8_t(255.f * (1.f - std::min(d / 30.f, 1.f)));
        }
    io::ImageGrid grid{.title = "Rendered stereo pair, first evaluation map (" + std::to_string(s) + "x" + std::to_string(s) + " px, shown 4x)",
                       .columns = 3, .scale = 4};
    grid.add(left, "left camera").add(right, "right camera").add(depth, "left depth (white: near, black: 30 m or more)");
    std::filesystem::create_directories(cfg.out);
    grid.write_png(std::filesystem::path(cfg.out) / "stereo.png");
    grid.write_svg(std::filesystem::path(cfg.out) / "stereo.svg");
}

int main(int argc, char** argv)
try {
    auto cfg = io::config_from_string<nav_run::RunConfig>(embedded_config);
    const auto args = cli::parse(cfg, argc, argv, {"pipeline", about, "pipeline --steps=12288 --out=results/pipeline_long"});
    if (args.quiet) cfg.progress = false;
    PARALLAX_ASSERT(cfg.extractor == "view_synthesis" && cfg.architecture == "cnn_ed" && cfg.preset == "cpu" && cfg.terrain == "indoor"
                        && cfg.resolution == 64,
                    "pipeline: runs the CNN (Encoder-Decoder) view-synthesis setup, CPU preset, 64x64 indoor; other setups: train_navigation");
    std::printf("parallax pipeline (small embedded scale of the thesis's navigation experiment)\n");
    write_stereo(cfg);
    const auto report = nav_run::run<Env, Extractor>(cfg, [](const std::string& s) {
        std::fputs(s.c_str(), stdout);
        std::fflush(stdout);
    });
    std::printf("pipeline: done (%s); stereo.png shows the rendered left | right | depth the auxiliary task learns from\n",
                report["markdown_row"].get<std::string>().c_str());
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "pipeline: %s\n", e.what());
    return 1;
}
