// examples/pipeline.cpp: the main job (README quick start, `bash scripts/main.sh`): the thesis's navigation experiment at an embedded small scale.
//
// Two agents on the indoor world at 32x32 (a thesis setting, Table IX), each trained, evaluated
// deterministically on fixed maps, also with image or navigation features masked (Tables IV and
// VIII), and reported with its learning curve and trajectories:
//   1. ground_truth_depth: PPO on the simulator's true depth (the ceiling of Decision 22). It learns
//      within the job's minutes: the proof that the environment, the reward and PPO work, and its
//      masked-image row shows the policy steers by what it sees.
//   2. view_synthesis: the thesis's agent, the CNN (Encoder-Decoder) view-synthesis auxiliary task at
//      the CPU preset, for as many steps as a few minutes hold: far too few to learn (the auxiliary
//      step is most of its cost), so its row shows the pipeline end to end, not the result; the
//      study program's runs (results/navigation/, examples/reproduce_navigation.cpp) are the result.
// Writes results/pipeline/{report.md, report.json, stereo.png} and per agent <name>/{report.*,
// progress.png, top_view.png, seed_1/{log.jsonl, checkpoint.bin}}. A re-run resumes from the checkpoints
// (delete results/pipeline to start afresh).
//   pipeline                                          embedded default configuration
//   pipeline --ceiling.steps=200000 --view_synthesis.steps=20000    overrides;  pipeline --config my.json
#include "cli.hpp"
#include "nav_run.hpp"

#include "parallax/io/image_grid.hpp"
#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/rl/feature_extractor.hpp"
#include "parallax/rl/ground_truth_depth.hpp"

#include <cstdio>

using namespace parallax;

struct PipelineConfig {
    nav_run::RunConfig ceiling, view_synthesis;
    std::string out = "results/pipeline";

    template <class V>
    void fields(V& v)
    {
        v("ceiling", ceiling);
        v("view_synthesis", view_synthesis);
        v("out", out);
    }
};

// 4 x 512 steps per rollout (SB3's 2048 transitions per update); evaluation on 5 fixed maps.
constexpr const char* embedded_config = R"({
  "out": "results/pipeline",
  "ceiling": {"extractor": "ground_truth_depth", "resolution": 32, "steps": 81920, "seeds": [1], "eval_every": 10240,
              "eval_episodes": 5, "final_episodes": 10, "checkpoint_every": 2,
              "agent": {"n_envs": 4, "ppo": {"n_steps": 512}}},
  "view_synthesis": {"extractor": "view_synthesis", "architecture": "cnn_ed", "preset": "cpu", "resolution": 32, "steps": 6144,
                     "seeds": [1], "eval_every": 2048, "eval_episodes": 5, "final_episodes": 10, "checkpoint_every": 1,
                     "agent": {"n_envs": 4, "ppo": {"n_steps": 256}}}
})";

using Env = sim::NavEnv<sim::Terrain::indoor, 32>;
using Ceiling = rl::GroundTruthDepth<Env::image_shape>;
using ViewSynthesis = rl::AuxFeatureExtractor<CnnEncoderDecoderCpu<Env::image_shape>, rl::AuxTask::view_synthesis>;

// Left | right | depth of the first evaluation map's first frame: what the auxiliary task learns
// from, and what the ceiling agent sees (its depth, min(d / 30 m, 1)), upscaled 8x to be seen.
void write_stereo(const nav_run::RunConfig& cfg, const std::filesystem::path& out)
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
    io::ImageGrid grid{.title = "Rendered stereo pair, first evaluation map (" + std::to_string(s) + "x" + std::to_string(s) + " px, shown 8x)",
                       .columns = 3, .scale = 8};
    grid.add(left, "left camera").add(right, "right camera").add(depth, "left depth (white: near, black: 30 m or more)");
    std::filesystem::create_directories(out);
    grid.write_png(out / "stereo.png");
    grid.write_svg(out / "stereo.svg");
}

int main(int argc, char** argv)
try {
    auto cfg = io::config_from_string<PipelineConfig>(embedded_config);
    const auto args = cli::parse(cfg, argc, argv,
                                 {"pipeline",
                                  "the main job: PPO drone navigation indoors at 32x32, first with the simulator's true depth (the ceiling, "
                                  "learns in minutes), then with the thesis's CNN (Encoder-Decoder) view-synthesis auxiliary task at a scale "
                                  "too small to learn; writes results/pipeline/report.md",
                                  "pipeline --ceiling.steps=200000 --view_synthesis.steps=20000"});
    if (args.quiet) cfg.ceiling.progress = cfg.view_synthesis.progress = false;
    // Each agent's folder lives in --out unless its own out was given.
    if (cfg.ceiling.out == nav_run::RunConfig{}.out) cfg.ceiling.out = (std::filesystem::path(cfg.out) / "ground_truth_depth").string();
    if (cfg.view_synthesis.out == nav_run::RunConfig{}.out) cfg.view_synthesis.out = (std::filesystem::path(cfg.out) / "view_synthesis").string();
    cfg.ceiling.validate();
    cfg.view_synthesis.validate();
    PARALLAX_ASSERT(cfg.ceiling.extractor == "ground_truth_depth" && cfg.view_synthesis.extractor == "view_synthesis" &&
                        cfg.ceiling.resolution == 32 && cfg.view_synthesis.resolution == 32 && cfg.view_synthesis.architecture == "cnn_ed" &&
                        cfg.view_synthesis.preset == "cpu" && cfg.ceiling.terrain == "indoor" && cfg.view_synthesis.terrain == "indoor",
                    "pipeline: runs ground_truth_depth and CNN (Encoder-Decoder) view synthesis, CPU preset, 32x32 indoor; other setups: "
                    "train_navigation, reproduce_navigation");
    auto print = [](const std::string& s) {
        std::fputs(s.c_str(), stdout);
        std::fflush(stdout);
    };
    std::printf("parallax pipeline (small embedded scale of the thesis's navigation experiment)\n");
    const auto ceiling = nav_run::run<Env, Ceiling>(cfg.ceiling, print);
    const auto vs = nav_run::run<Env, ViewSynthesis>(cfg.view_synthesis, print);
    write_stereo(cfg.view_synthesis, cfg.out);  // after the runs, which validate and check their resume before writing anything
    std::string md = "# parallax pipeline: the main job's report\n\n"
                     "PPO drone navigation indoors at 32x32 (SPEC Decisions 15-23), trained and evaluated deterministically on fixed "
                     "maps at the embedded scale below; each agent's folder holds its report, learning curve (progress.png) and "
                     "trajectories (top_view.png). stereo.png: the left | right | depth frames of the first evaluation map.\n\n"
                     "| agent | steps | reward (mean ± std) | mission progress (mean ± std) | success rate |\n|---|---|---|---|---|\n";
    auto row = [&](const char* name, const nav_run::RunConfig& c, const nav_run::Json& r) {
        const auto& f = r["final"];
        char b[400];
        std::snprintf(b, sizeof b, "| %s | %llu | %.1f ± %.1f | %.1f %% ± %.1f %% | %.1f %% |\n", name, (unsigned long long)c.steps,
                      f["reward"].get<double>(), f["reward_std"].get<double>(), 100 * f["progress"].get<double>(),
                      100 * f["progress_std"].get<double>(), 100 * f["success_rate"].get<double>());
        md += b;
        const auto& m = r["masked_first_seed"];
        if (m.contains("image")) {
            std::snprintf(b, sizeof b, "| %s, image features masked | | %.1f ± %.1f | %.1f %% ± %.1f %% | %.1f %% |\n", name,
                          m["image"]["reward"].get<double>(), m["image"]["reward_std"].get<double>(), 100 * m["image"]["progress"].get<double>(),
                          100 * m["image"]["progress_std"].get<double>(), 100 * m["image"]["success_rate"].get<double>());
            md += b;
        }
    };
    row("ground_truth_depth (ceiling)", cfg.ceiling, ceiling);
    row("view_synthesis, CNN (Encoder-Decoder), CPU preset", cfg.view_synthesis, vs);
    const auto success = [](const nav_run::Json& r, bool masked) {
        return 100 * (masked ? r["masked_first_seed"]["image"]["success_rate"] : r["final"]["success_rate"]).get<double>();
    };
    char b[900];
    std::snprintf(b, sizeof b,
                  "\nAt this scale the ceiling agent reached %.0f %% success, %.0f %% with its depth features replaced by uniform noise "
                  "(the difference is what it learned to see). The view-synthesis agent's %llu steps are far too few to learn (%.0f %% "
                  "success; the thesis trains 1M steps, with a steep phase in the first 200k): the navigation study "
                  "(results/navigation/, examples/reproduce_navigation.cpp) reports what it reaches at a larger scale. The thesis "
                  "(Table IX, 32x32, 1M steps): reward 23.4 ± 15.3, progress 69.1 %% ± 22.8 %%, success 20 %%.\n",
                  success(ceiling, false), success(ceiling, true), (unsigned long long)cfg.view_synthesis.steps, success(vs, false));
    md += b;
    io::write_file_atomic(std::filesystem::path(cfg.out) / "report.md", md);
    io::write_file_atomic(std::filesystem::path(cfg.out) / "report.json",
                          nav_run::Json{{"ground_truth_depth", ceiling}, {"view_synthesis", vs}}.dump(2) + "\n");
    std::printf("pipeline: done; wrote %s/report.md (ground_truth_depth %s; view_synthesis %s)\n", cfg.out.c_str(),
                ceiling["markdown_row"].get<std::string>().c_str(), vs["markdown_row"].get<std::string>().c_str());
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "pipeline: %s\n", e.what());
    return 1;
}
