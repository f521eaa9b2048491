// examples/reproduce_navigation.cpp: the thesis's navigation studies (Figs. 9, 11, 12; Tables IV, V, VIII, IX) as one program.
//
// A study is a grid of (setup, seed) runs; each run is examples/nav_run.hpp's run_seed in
// <out>/runs/<setup>/seed_<n>/ (checkpoint, log, result.json), so runs are shared between studies
// (the masked study reads the extractors study's runs; the rigs study reuses its 0.48 m row), a
// --time_budget stops cleanly after a checkpoint, a re-run with the same --out resumes every
// unfinished run exactly, and --shard=i/n takes every n-th run from the i-th (the grid's order is
// fixed: seeds outermost, so an interrupted study has every setup at its first seeds). After each
// run, <out>/<study>.md and .json are rewritten from every result present (also a --report-only run
// after shards were copied together): mean +- std over the pooled final episodes of all finished
// seeds (the thesis pools 4 seeds x 10 episodes), the thesis's figure beside ours, the scale, and
// the evaluation curves as a figure.
//   reproduce_navigation --study=extractors --resolution=32 --seeds=[1,2,3,4] --steps=300000 --time_budget=3600
//   reproduce_navigation --study=masked          (after extractors: Tables IV and VIII from its checkpoints' results)
//   reproduce_navigation --study=rigs --shard=0/2    (Table IX / Fig. 12; the other half with --shard=1/2)
//   reproduce_navigation --study=outdoor --resolution=64    (Fig. 11)
#include "cli.hpp"
#include "nav_run.hpp"

#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/rl/cnn_feature_encoder.hpp"
#include "parallax/rl/feature_extractor.hpp"
#include "parallax/rl/ground_truth_depth.hpp"
#if PARALLAX_EXAMPLES_MPI
#include "parallax/dist/mpi.hpp"
#endif

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

using namespace parallax;
using nav_run::Json;

struct StudyConfig {
    std::string study = "extractors";        // extractors | masked | rigs | outdoor
    std::uint64_t steps = 300'000;           // per run (the thesis: 1,000,000)
    std::vector<std::uint64_t> seeds = {1, 2, 3, 4};
    std::size_t resolution = 32;             // extractors, masked, outdoor (rigs runs its own)
    std::vector<std::string> setups;         // only these setups of the study (empty: all)
    double time_budget = 0;                  // s of training in this process, 0 = none
    std::string shard = "0/1";               // i/n: runs i, i + n, i + 2n, ... of the grid
    bool report_only = false;                // write the report from the results present, train nothing
    std::string out = "results/navigation";
    std::size_t threads = 0;                 // 0: every core
    std::uint64_t eval_every = 20'000;
    std::size_t eval_episodes = 10;
    std::size_t final_episodes = 10;         // per seed (the thesis: 10 per seed, 40 in all)
    std::uint64_t eval_seed = 2023;
    std::uint64_t checkpoint_every = 5;      // rollouts
    double episode_seconds = 80;             // the episode's time limit (AvoidBench's 80 s; tests shorten it)
    bool progress = true;
    rl::NavPpoConfig agent = [] {
        rl::NavPpoConfig a;
        a.n_envs = 4;
        a.ppo.n_steps = 512;  // 4 x 512 = SB3's 2048 transitions per update
        return a;
    }();

    template <class V>
    void fields(V& v)
    {
        v("study", study);
        v("steps", steps);
        v("seeds", seeds);
        v("resolution", resolution);
        v("setups", setups);
        v("time_budget", time_budget);
        v("shard", shard);
        v("report_only", report_only);
        v("out", out);
        v("threads", threads);
        v("eval_every", eval_every);
        v("eval_episodes", eval_episodes);
        v("final_episodes", final_episodes);
        v("eval_seed", eval_seed);
        v("checkpoint_every", checkpoint_every);
        v("episode_seconds", episode_seconds);
        v("progress", progress);
        v("agent", agent);
    }
};

// One row of a study: an extractor on a terrain, resolution and rig, with the thesis's figure if it has one.
struct Setup {
    std::string name, extractor, terrain = "indoor";
    std::size_t resolution = 32;
    float baseline = 0.48f;
    bool symmetric = false;
    std::string thesis;  // "reward | progress | success" as the thesis prints them, or why there is none
    std::string key() const
    {
        char b[160];
        std::snprintf(b, sizeof b, "%s_%zupx_%s%.2fm_%s", terrain.c_str(), resolution, symmetric ? "S" : "A", double(baseline), extractor.c_str());
        return b;
    }
};

namespace {

void print(const std::string& s)
{
    std::fputs(s.c_str(), stdout);
    std::fflush(stdout);
}

const char* no_table_v = "not in the thesis's text (Table V's rows did not survive its extraction; Fig. 9 orders depth > view synthesis > "
                         "autoencoder ~ none)";

std::vector<Setup> study_setups(const StudyConfig& c)
{
    const std::size_t r = c.resolution;
    std::vector<Setup> s;
    if (c.study == "extractors" || c.study == "masked") {
        s.push_back({"ground_truth_depth (ceiling, not in the thesis)", "ground_truth_depth", "indoor", r, 0.48f, false, "-"});
        s.push_back({"none (end-to-end)", "none", "indoor", r, 0.48f, false, no_table_v});
        s.push_back({"autoencoder", "autoencoder", "indoor", r, 0.48f, false, no_table_v});
        s.push_back({"view_synthesis", "view_synthesis", "indoor", r, 0.48f, false,
                     r == 64 ? "21.5 ± 15.2 | 59.7 % ± 28.3 % | 25 %" : "23.4 ± 15.3 | 69.1 % ± 22.8 % | 20 % (Table IX, 32x32)"});
        s.push_back({"depth_output", "depth_output", "indoor", r, 0.48f, false, no_table_v});
        s.push_back({"depth_bottleneck", "depth_bottleneck", "indoor", r, 0.48f, false, no_table_v});
    } else if (c.study == "rigs") {
        s.push_back({"monocular (autoencoder), 64x64", "autoencoder", "indoor", 64, 0.48f, false, "15.1 ± 11.4 | 53.8 % ± 23.5 % | 7.5 %"});
        s.push_back({"symmetric 0.12 m, 64x64", "view_synthesis", "indoor", 64, 0.12f, true, "19.2 ± 11.3 | 64.2 % ± 19.9 % | 10 %"});
        s.push_back({"asymmetric 0.24 m, 64x64", "view_synthesis", "indoor", 64, 0.24f, false, "21.3 ± 14.2 | 63.0 % ± 25.7 % | 20 %"});
        s.push_back({"asymmetric 0.48 m, 32x32", "view_synthesis", "indoor", 32, 0.48f, false, "23.4 ± 15.3 | 69.1 % ± 22.8 % | 20 %"});
        s.push_back({"asymmetric 0.48 m, 64x64", "view_synthesis", "indoor", 64, 0.48f, false, "21.5 ± 15.2 | 59.7 % ± 28.3 % | 25 %"});
    } else if (c.study == "outdoor") {
        s.push_back({"ground_truth_depth outdoors (ceiling)", "ground_truth_depth", "outdoor", r, 0.48f, false, "-"});
        s.push_back({"view_synthesis outdoors", "view_synthesis", "outdoor", r, 0.48f, false, "a curve only (Fig. 11): learns more slowly than indoors"});
    } else {
        throw io::Error("format", "command line", "--study must be extractors, masked, rigs or outdoor (got '" + c.study + "')");
    }
    if (!c.setups.empty()) {
        std::vector<Setup> keep;
        for (const auto& x : s)
            if (std::find(c.setups.begin(), c.setups.end(), x.extractor) != c.setups.end() ||
                std::find(c.setups.begin(), c.setups.end(), x.name) != c.setups.end())
                keep.push_back(x);
        s = keep;
    }
    return s;
}

nav_run::RunConfig run_config(const StudyConfig& c, const Setup& s)
{
    nav_run::RunConfig r;
    r.extractor = s.extractor;
    r.architecture = "cnn_ed";
    r.preset = "cpu";
    r.terrain = s.terrain;
    r.resolution = s.resolution;
    r.baseline = s.baseline;
    r.symmetric = s.symmetric;
    r.steps = c.steps;
    r.threads = c.threads;
    r.eval_every = c.eval_every;
    r.eval_episodes = c.eval_episodes;
    r.eval_seed = c.eval_seed;
    r.final_episodes = c.final_episodes;
    r.masked = true;
    r.checkpoint_every = c.checkpoint_every;
    r.progress = c.progress;
    r.out = (std::filesystem::path(c.out) / "runs" / s.key()).string();
    r.agent = c.agent;
    r.env.time_limit = c.episode_seconds;
    return r;
}

// The environment parameters of a run, as nav_run::run derives them.
template <class Env, class Extractor>
typename Env::Params env_params(const nav_run::RunConfig& cfg)
{
    typename Env::Params p = Env::terrain == sim::Terrain::outdoor ? sim::NavEnvParams::outdoor() : sim::NavEnvParams::indoor();
    p.time_limit = cfg.env.time_limit;
    p.baseline = cfg.baseline;
    if (cfg.symmetric) p.left_camera[1] = cfg.baseline / 2;
    p.render_right = cfg.extractor == "view_synthesis";
    return p;
}

template <class Env, class Extractor>
nav_run::SeedResult run_typed(const nav_run::RunConfig& cfg, std::uint64_t seed, std::optional<std::chrono::steady_clock::time_point> deadline)
{
    ThreadPool pool(nav_run::rollout_threads(cfg, rl::NavPpo<Env, Extractor>::auxiliary));
    std::filesystem::create_directories(cfg.out);
    return nav_run::run_seed<Env, Extractor>(cfg, env_params<Env, Extractor>(cfg), seed, pool, print, deadline);
}

template <class Env>
nav_run::SeedResult run_env(const nav_run::RunConfig& cfg, std::uint64_t seed, std::optional<std::chrono::steady_clock::time_point> deadline)
{
    using Img = typename Env::image_shape;
    using Net = CnnEncoderDecoderCpu<Img>;
    using rl::AuxTask;
    const std::string& x = cfg.extractor;
    if (x == "ground_truth_depth") return run_typed<Env, rl::GroundTruthDepth<Img>>(cfg, seed, deadline);
    if (x == "view_synthesis") return run_typed<Env, rl::AuxFeatureExtractor<Net, AuxTask::view_synthesis>>(cfg, seed, deadline);
    if constexpr (Env::terrain == sim::Terrain::indoor) {
        if (x == "none") return run_typed<Env, rl::CnnFeatureEncoder<Img, 16>>(cfg, seed, deadline);
        if (x == "autoencoder") return run_typed<Env, rl::AuxFeatureExtractor<Net, AuxTask::autoencoder>>(cfg, seed, deadline);
        if (x == "depth_output") return run_typed<Env, rl::AuxFeatureExtractor<Net, AuxTask::depth_output>>(cfg, seed, deadline);
        if (x == "depth_bottleneck") return run_typed<Env, rl::AuxFeatureExtractor<Net, AuxTask::depth_bottleneck>>(cfg, seed, deadline);
    }
    throw io::Error("format", "command line", "reproduce_navigation: the extractor '" + x + "' is not compiled for " + cfg.terrain);
}

nav_run::SeedResult run_unit(const nav_run::RunConfig& cfg, std::uint64_t seed, std::optional<std::chrono::steady_clock::time_point> deadline)
{
    using sim::NavEnv;
    using sim::Terrain;
    const bool indoor = cfg.terrain == "indoor";
    if (indoor && cfg.resolution == 32) return run_env<NavEnv<Terrain::indoor, 32>>(cfg, seed, deadline);
    if (indoor && cfg.resolution == 64) return run_env<NavEnv<Terrain::indoor, 64>>(cfg, seed, deadline);
    if (!indoor && cfg.resolution == 32) return run_env<NavEnv<Terrain::outdoor, 32>>(cfg, seed, deadline);
    if (!indoor && cfg.resolution == 64) return run_env<NavEnv<Terrain::outdoor, 64>>(cfg, seed, deadline);
    throw io::Error("format", "command line", "--resolution must be 32 or 64");
}

// What is on disk for one run: result.json when finished, else the evaluations logged so far.
std::optional<nav_run::SeedResult> read_run(const nav_run::RunConfig& cfg, std::uint64_t seed)
{
    namespace fs = std::filesystem;
    const fs::path dir = nav_run::seed_dir(cfg.out, seed);
    if (fs::exists(dir / "result.json")) {
        return nav_run::seed_result_from_json(io::read_json(dir / "result.json"));
    }
    if (!fs::exists(dir / "log.jsonl")) return std::nullopt;
    nav_run::SeedResult r;
    for (const Json& j : nav_run::read_log(dir / "log.jsonl")) {
        if (j.value("type", "") == "train") r.seconds = j.value("seconds", r.seconds);
        if (j.value("type", "") != "eval") continue;
        r.eval_steps.push_back(j.at("steps").get<double>());
        r.eval_progress.push_back(j.at("progress").get<double>());
        r.eval_reward.push_back(j.at("reward").get<double>());
    }
    return r;
}

std::string machine()
{
    std::ifstream f("/proc/cpuinfo");
    std::string model = "unknown CPU";
    for (std::string l; std::getline(f, l);)
        if (l.rfind("model name", 0) == 0) {
            model = l.substr(l.find(':') + 2);
            break;
        }
#if defined(__AVX512F__)
    const char* isa = "AVX-512";
#elif defined(__AVX2__)
    const char* isa = "AVX2";
#else
    const char* isa = "baseline ISA";
#endif
    return model + " (" + isa + "), " + std::to_string(default_thread_count()) + " hardware threads";
}

std::string fmt(const char* f, double a, double b = 0, double c = 0)
{
    char buf[128];
    std::snprintf(buf, sizeof buf, f, a, b, c);
    return buf;
}

struct Row {
    Setup setup;
    std::vector<nav_run::SeedResult> finished;  // seeds trained to the end
    std::size_t seeds_started = 0;
    nav_run::Curve curve;
    double seconds = 0;
};

void write_report(const StudyConfig& c, const std::vector<Setup>& setups, double wall)
{
    namespace fs = std::filesystem;
    std::vector<Row> rows;
    for (const auto& s : setups) {
        Row row{s, {}, 0, {s.name, {}, {}, {}}, 0};
        const auto cfg = run_config(c, s);
        std::vector<nav_run::SeedResult> all;
        for (auto seed : c.seeds)
            if (auto r = read_run(cfg, seed)) {
                ++row.seeds_started;
                row.seconds += r->seconds;
                if (r->finished) row.finished.push_back(*r);
                all.push_back(*r);
            }
        // Mean and std over the seeds that reached each evaluation step.
        for (std::size_t k = 0;; ++k) {
            double m = 0, v = 0, n = 0, at = 0;
            for (const auto& r : all)
                if (k < r.eval_progress.size()) m += r.eval_progress[k], n += 1, at = r.eval_steps[k];
            if (n == 0) break;
            m /= n;
            for (const auto& r : all)
                if (k < r.eval_progress.size()) v += (r.eval_progress[k] - m) * (r.eval_progress[k] - m) / n;
            row.curve.steps.push_back(at);
            row.curve.mean.push_back(m);
            row.curve.sd.push_back(std::sqrt(v));
        }
        rows.push_back(std::move(row));
    }
    const bool masked = c.study == "masked";
    const std::string title = c.study == "extractors" ? "Feature extractors (Fig. 9, Table V)"
                              : masked                ? "Masked features (Tables IV and VIII)"
                              : c.study == "rigs"     ? "Stereo rigs (Fig. 12, Table IX)"
                                                      : "Outdoors (Fig. 11)";
    std::string md = "# Navigation study: " + title + "\n\n";
    md += "**Scale.** " + std::to_string(c.steps) + " environment steps per run (the thesis: 1,000,000), seeds";
    for (auto s : c.seeds) md += " " + std::to_string(s);
    md += "; CNN (Encoder-Decoder) nets at the CPU preset (base 16 channels; the thesis: 56); PPO with " + std::to_string(c.agent.n_envs) +
          " environments x " + std::to_string(c.agent.ppo.n_steps) + " steps per rollout, minibatch " + std::to_string(c.agent.ppo.batch_size) +
          ", " + std::to_string(c.agent.ppo.n_epochs) + " epochs, reward scaling " + (c.agent.ppo.normalize_rewards ? "on" : "off") +
          ", auxiliary schedule " + c.agent.aux_schedule + "; evaluation every " + std::to_string(c.eval_every) + " steps on " +
          std::to_string(c.eval_episodes) + " fixed maps, final table over " + std::to_string(c.final_episodes) +
          " deterministic episodes per finished seed, pooled (as the thesis pools 4 x 10). Machine: " + machine() + ". Training wall time: " +
          fmt("%.0f", wall) + " s in the sitting that wrote this report";
    double total = 0;
    for (const auto& r : rows) total += r.seconds;
    md += fmt(", %.1f h summed over all runs so far.\n\n", total / 3600);
    Json jrows = Json::array();
    auto summary_cells = [](const nav_run::Summary& s) {
        return fmt("%.1f ± %.1f", s.reward, s.reward_sd) + " | " + fmt("%.1f %% ± %.1f %%", 100 * s.progress, 100 * s.progress_sd) + " | " +
               fmt("%.1f %%", 100 * s.success);
    };
    if (!masked) {
        md += "| setup | seeds finished | reward (μ ± σ) | mission progress (μ ± σ) | success rate | thesis: reward \\| progress \\| success |\n"
              "|---|---|---|---|---|---|\n";
    } else {
        md += "Image features masked (Table IV): every image feature replaced by a uniform draw within its observed range.\n\n"
              "| setup | seeds finished | reward | mission progress | success rate | masked: reward | masked: mission progress | masked: "
              "success rate |\n|---|---|---|---|---|---|---|---|\n";
    }
    for (const auto& r : rows) {
        std::vector<rl::NavEpisode> eps;
        for (const auto& f : r.finished) eps.insert(eps.end(), f.final_episodes.begin(), f.final_episodes.end());
        const nav_run::Summary s = nav_run::summarize(eps);
        const std::string done = std::to_string(r.finished.size()) + " of " + std::to_string(c.seeds.size()) +
                                 (r.seeds_started > r.finished.size() ? " (+" + std::to_string(r.seeds_started - r.finished.size()) + " unfinished)" : "");
        Json jr = {{"setup", r.setup.name}, {"key", r.setup.key()}, {"seeds_finished", r.finished.size()}, {"seeds_started", r.seeds_started},
                   {"final", nav_run::to_json(s)}, {"thesis", r.setup.thesis}, {"train_seconds", r.seconds},
                   {"curve", {{"steps", r.curve.steps}, {"progress_mean", r.curve.mean}, {"progress_std", r.curve.sd}}}};
        const std::string cells = r.finished.empty() ? "- | - | -" : summary_cells(s);
        if (!masked) {
            std::string thesis = r.setup.thesis;  // its cells are " | "-separated: escape them inside one markdown cell
            for (std::size_t p = thesis.find(" | "); p != std::string::npos; p = thesis.find(" | ", p + 4)) thesis.replace(p, 3, " \\| ");
            md += "| " + r.setup.name + " | " + done + " | " + cells + " | " + thesis + " |\n";
        } else {
            // Pool the masked evaluations: each seed stored summaries (mean/std of its episodes) per mask.
            Json per_mask = Json::object();
            for (const auto& f : r.finished)
                for (const auto& item : f.masked.items()) per_mask[item.key()].push_back(item.value());
            auto pooled = [&](const std::string& name) -> std::string {
                if (!per_mask.contains(name)) return "- | - | -";
                double rw = 0, pr = 0, su = 0, rw2 = 0, pr2 = 0, n = 0;
                for (const auto& m : per_mask[name]) {  // pooled mean and std from per-seed means and stds of equal counts
                    const double k = m["episodes"].get<double>();
                    rw += k * m["reward"].get<double>(), pr += k * m["progress"].get<double>(), su += k * m["success_rate"].get<double>();
                    rw2 += k * (std::pow(m["reward_std"].get<double>(), 2) + std::pow(m["reward"].get<double>(), 2));
                    pr2 += k * (std::pow(m["progress_std"].get<double>(), 2) + std::pow(m["progress"].get<double>(), 2));
                    n += k;
                }
                rw /= n, pr /= n, su /= n;
                nav_run::Summary p;
                p.reward = rw, p.progress = pr, p.success = su;
                p.reward_sd = std::sqrt(std::max(0.0, rw2 / n - rw * rw)), p.progress_sd = std::sqrt(std::max(0.0, pr2 / n - pr * pr));
                return summary_cells(p);
            };
            md += "| " + r.setup.name + " | " + done + " | " + cells + " | " + pooled("image") + " |\n";
            jr["masked"] = per_mask;
            if (r.setup.extractor == "view_synthesis") {
                static constexpr const char* names[7] = {"x_t", "y_t", "z_t", "v_x", "v_y", "v_z", "w_z"};
                static constexpr const char* thesis[7] = {"18.4 ± 15.8 | 56.1 % ± 25.4 % | 17.5 %", "23.9 ± 15.0 | 64.9 % ± 23.5 % | 27.5 %",
                                                          "25.4 ± 15.6 | 65.9 % ± 23.5 % | 32.5 %", "20.2 ± 14.1 | 61.4 % ± 22.2 % | 17.5 %",
                                                          "23.4 ± 16.1 | 63.7 % ± 25.9 % | 27.5 %", "21.3 ± 17.4 | 59.1 % ± 24.7 % | 25.0 %",
                                                          "27.5 ± 14.7 | 71.9 % ± 16.9 % | 32.5 %"};
                std::string t8 = "\nNavigation features masked, view synthesis (Table VIII; the thesis at 64x64, 1M steps):\n\n"
                                 "| masked feature | reward | mission progress | success rate | thesis: reward \\| progress \\| success |\n"
                                 "|---|---|---|---|---|\n";
                t8 += "| none | " + cells + " | 21.5 ± 15.2 \\| 59.7 % ± 28.3 % \\| 25 % |\n";
                for (std::size_t i = 0; i < 7; ++i) {
                    std::string th = thesis[i];
                    for (std::size_t p = th.find(" | "); p != std::string::npos; p = th.find(" | ", p + 4)) th.replace(p, 3, " \\| ");
                    t8 += "| " + std::string(names[i]) + " | " + pooled(names[i]) + " | " + th + " |\n";
                }
                jr["table_viii"] = t8;
            }
        }
        jrows.push_back(jr);
    }
    if (masked)
        for (const auto& jr : jrows)
            if (jr.contains("table_viii")) md += jr["table_viii"].get<std::string>();
    md += "\nThesis (Table IV, 64x64, 1M steps): CNN (Encoder-Decoder) view synthesis 21.5 ± 15.2 | 59.7 % ± 28.3 % | 25 %; with masked image "
          "features -2.4 ± 2.7 | 7.6 % ± 7.9 % | 0 %.\n";
    std::vector<nav_run::Curve> curves;
    for (const auto& r : rows)
        if (!r.curve.steps.empty()) curves.push_back(r.curve);
    const fs::path fig = fs::path(c.out) / (c.study + ".png");
    if (!curves.empty()) nav_run::plot_progress(curves, double(c.steps), fig);
    md += "\n![Evaluation mission progress against environment steps, mean ± std over seeds](" + c.study +
          ".png)\n\nFigure: mission progress of the deterministic evaluation episodes against environment steps, mean (line) ± std "
          "(band) over the seeds that reached each point; series in the table's order.\n";
    md += "\nReproduce: `reproduce_navigation --study=" + c.study + " --resolution=" + std::to_string(c.resolution) + " --steps=" +
          std::to_string(c.steps) + " --out=" + c.out + "` (add --time-budget=SECONDS to work in sittings; a re-run resumes).\n";
    Json report = {{"program", "reproduce_navigation"}, {"study", c.study}, {"config", io::to_json(c)}, {"machine", machine()}, {"rows", jrows}};
    io::write_file_atomic(fs::path(c.out) / (c.study + ".json"), report.dump(2) + "\n");
    io::write_file_atomic(fs::path(c.out) / (c.study + ".md"), md);
}

}  // namespace

// Under mpirun every rank is one shard of the grid, and rank 0 gathers the ranks' result.json files (so
// no shared file system is needed) and writes the report. Started without mpirun, the program never
// initialises MPI (cli::launched_by_mpirun).
#if PARALLAX_EXAMPLES_MPI

// The result.json of every (setup, seed) run this rank finished, keyed by the run's folder under --out.
std::string finished_runs(const StudyConfig& c, const std::vector<Setup>& setups)
{
    Json j = Json::object();
    for (const auto& s : setups)
        for (auto seed : c.seeds) {
            const auto dir = nav_run::seed_dir(run_config(c, s).out, seed);
            if (std::filesystem::exists(dir / "result.json")) j[std::filesystem::relative(dir, c.out).generic_string()] = io::read_json(dir / "result.json");
        }
    return j.dump();
}

// Rank 0 writes the other ranks' results where its own --out lacks them (a rank's own are on its disk).
void store_runs(const StudyConfig& c, const std::vector<std::string>& per_rank)
{
    for (const auto& text : per_rank) {
        const Json runs = io::parse_json(text, "a rank's results");  // named: items() of a temporary would dangle in the loop
        for (const auto& [key, result] : runs.items()) {
            const auto path = std::filesystem::path(c.out) / key / "result.json";
            if (std::filesystem::exists(path)) continue;
            std::filesystem::create_directories(path.parent_path());
            io::write_file_atomic(path, result.dump(1));
        }
    }
}
#endif

// world: mpirun's ranks, or null for one process.
int study(int argc, char** argv, [[maybe_unused]] const cli::World* world)
{
    StudyConfig cfg;
    const auto args = cli::parse(cfg, argc, argv,
                                 {"reproduce_navigation",
                                  "the thesis's navigation studies (extractors: Fig. 9 / Table V; masked: Tables IV and VIII; rigs: Fig. 12 / "
                                  "Table IX; outdoor: Fig. 11) as resumable, shardable grids of (setup, seed) runs; writes <out>/<study>.{md,json,png}.\n"
                                  "Under mpirun -np N each rank runs every N-th run and rank 0 gathers the results and writes the report.",
                                  "reproduce_navigation --study=extractors --resolution=32 --steps=300000 --time-budget=3600\n"
                                  "reproduce_navigation --study=rigs --shard=1/2 --out=results/navigation\n"
                                  "mpirun -np 4 reproduce_navigation --study=extractors --threads=1"});
    if (args.quiet) cfg.progress = false;
    unsigned shard = 0, shards = 1;
    PARALLAX_ASSERT(std::sscanf(cfg.shard.c_str(), "%u/%u", &shard, &shards) == 2 && shards > 0 && shard < shards,
                    "reproduce_navigation: --shard must be i/n with 0 <= i < n");
    PARALLAX_ASSERT(!cfg.seeds.empty() && cfg.steps > 0 && cfg.eval_every > 0 && cfg.final_episodes > 0,
                    "reproduce_navigation: --seeds must be non-empty and --steps, --eval_every, --final_episodes > 0");
    const auto setups = study_setups(cfg);
    PARALLAX_ASSERT(!setups.empty(), "reproduce_navigation: --setups selected none of the study's setups");
    bool reporter = true;  // the process that writes the report: rank 0 under mpirun
#if PARALLAX_EXAMPLES_MPI
    if (world) {
        PARALLAX_ASSERT(world->size() == 1 || shards == 1, "reproduce_navigation: under mpirun every rank is one shard; drop --shard");
        shard = unsigned(world->rank()), shards = unsigned(world->size());
        reporter = world->root();
    }
#endif
    std::filesystem::create_directories(cfg.out);
    const auto t0 = std::chrono::steady_clock::now();
    std::optional<std::chrono::steady_clock::time_point> deadline;
    if (cfg.time_budget > 0) deadline = t0 + std::chrono::milliseconds(std::int64_t(cfg.time_budget * 1000));
    auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
    auto run_grid = [&] {
        std::size_t unit = 0;
        for (auto seed : cfg.seeds)
            for (const auto& s : setups) {
                if (unit++ % shards != shard) continue;
                if (deadline && std::chrono::steady_clock::now() >= *deadline) {
                    print("reproduce_navigation: time budget spent; re-run the same command to resume\n");
                    return;
                }
                print("== " + s.name + " (" + s.key() + "), seed " + std::to_string(seed) + "\n");
                run_unit(run_config(cfg, s), seed, deadline);
                if (reporter) write_report(cfg, setups, wall());
            }
    };
    if (!cfg.report_only) run_grid();
#if PARALLAX_EXAMPLES_MPI
    if (world && world->size() > 1) {
        const auto per_rank = world->gather(finished_runs(cfg, setups));
        if (reporter) store_runs(cfg, per_rank);
    }
#endif
    if (!reporter) return 0;
    write_report(cfg, setups, wall());
    print("reproduce_navigation: wrote " + cfg.out + "/" + cfg.study + ".{md,json,png}\n");
    return 0;
}

int main(int argc, char** argv)
{
    return cli::run("reproduce_navigation", argc, argv, [&](const cli::World* world) { return study(argc, argv, world); });
}
