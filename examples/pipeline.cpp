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
#include "nav_run.hpp"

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
    io::Image8 img{3 * s, s, 3, std::vector<std::uint8_t>(3 * s * s * 3)};
    for (std::size_t y = 0; y < s; ++y)
        for (std::size_t x = 0; x < s; ++x)
            for (std::size_t k = 0; k < 3; ++k) {
                img.at(y, x, k) = env.left_frame().pixel(int(x), int(y))[k];
                img.at(y, s + x, k) = env.right_frame().pixel(int(x), int(y))[k];
                const float d = env.left_frame().depth_at(int(x), int(y));
                img.at(y, 2 * s + x, k) = std::uint8_t(255.f * (1.f - std::min(d / 30.f, 1.f)));
            }
    std::filesystem::create_directories(cfg.out);
    io::write_png(std::filesystem::path(cfg.out) / "stereo.png", img);
}

int main(int argc, char** argv)
try {
    auto cfg = io::config_from_string<nav_run::RunConfig>(embedded_config);
    io::apply_command_line(cfg, argc, argv);
    cfg.validate();
    PARALLAX_ASSERT(cfg.extractor == "view_synthesis" && cfg.architecture == "cnn_ed" && cfg.preset == "cpu" && cfg.terrain == "indoor"
                        && cfg.resolution == 64,
                    "pipeline: runs the CNN (Encoder-Decoder) view-synthesis setup, CPU preset, 64x64 indoor; other setups: train_navigation");
    std::printf("parallax pipeline (small embedded scale of the thesis's navigation experiment)\n");
    const auto report = nav_run::run<Env, Extractor>(cfg, [](const std::string& s) {
        std::fputs(s.c_str(), stdout);
        std::fflush(stdout);
    });
    write_stereo(cfg);  // after the run, which validates and checks the resume before writing anything
    std::printf("pipeline: done (%s); stereo.png shows the rendered left | right | depth the auxiliary task learns from\n",
                report["markdown_row"].get<std::string>().c_str());
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "pipeline: %s\n", e.what());
    return 1;
}
