// examples/nav_run.hpp: the navigation training run shared by train_navigation.cpp and pipeline.cpp.
//
// One run = one extractor on one environment for several seeds. Per seed: PPO with the auxiliary
// task, a progress bar (steps/s, episode reward, auxiliary loss, ETA), an evaluation every
// eval_every steps (eval_episodes deterministic episodes on fixed maps), a JSON-lines log and an
// atomic checkpoint of the whole training state that a re-run resumes exactly. At the end: final and
// masked evaluations, mission progress against steps (mean +- std over seeds, Figs. 6/9/11), a top
// view of the evaluation trajectories (Fig. 8) and a markdown row (Tables IV, V, VIII, IX).
#pragma once

#include "parallax/io/atomic_file.hpp"
#include "parallax/io/checkpoint.hpp"
#include "parallax/io/json_config.hpp"
#include "parallax/io/plot.hpp"
#include "parallax/rl/nav_ppo.hpp"
#include "parallax/sim/nav_env.hpp"

#include "progress.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

namespace nav_run {

using namespace parallax;
using io::Json;

struct RunConfig {
    std::string extractor = "view_synthesis";  // none | autoencoder | view_synthesis | depth_output | depth_bottleneck
    std::string architecture = "cnn_ed";       // cnn_ed | cnn_unet | swin_ed | swin_unet
    std::string preset = "cpu";                // cpu | paper (Decision 2)
    std::string terrain = "indoor";            // indoor | outdoor
    std::size_t resolution = 64;               // 64 | 32
    float baseline = 0.48f;                    // m, stereo rig (Table IX)
    bool symmetric = false;                    // true: both cameras at +-B/2 (AvoidBench's rig)
    std::uint64_t steps = 1'000'000;
    std::vector<std::uint64_t> seeds = {1, 2, 3, 4};
    std::size_t threads = 0;                   // 0: every core
    std::uint64_t eval_every = 100'000;        // Decision 20
    std::size_t eval_episodes = 10;
    std::uint64_t eval_seed = 2023;            // the fixed evaluation maps
    std::size_t final_episodes = 10;           // final table (the thesis: 10 per seed, 40 in all)
    bool masked = true;                        // Tables IV and VIII after training
    std::uint64_t checkpoint_every = 10;       // rollouts
    bool resume = true;
    bool progress = true;                      // false (or --quiet): no progress bar / lines (examples/progress.hpp)
    std::string out = "results/train_navigation";
    rl::NavPpoConfig agent;
    sim::NavEnvParams env;

    template <class V>
    void fields(V& v)
    {
        v("extractor", extractor);
        v("architecture", architecture);
        v("preset", preset);
        v("terrain", terrain);
        v("resolution", resolution);
        v("baseline", baseline);
        v("symmetric", symmetric);
        v("steps", steps);
        v("seeds", seeds);
        v("threads", threads);
        v("eval_every", eval_every);
        v("eval_episodes", eval_episodes);
        v("eval_seed", eval_seed);
        v("final_episodes", final_episodes);
        v("masked", masked);
        v("checkpoint_every", checkpoint_every);
        v("resume", resume);
        v("progress", progress);
        v("out", out);
        v("agent", agent);
        v("env", env);
    }
    // Every value the run divides by, loops over or names a folder with, checked before anything is
    // written (issue 18: eval_every = 0 was a SIGFPE, seeds = [] a SIGSEGV, after config.json was written).
    void validate() const
    {
        using io::check_config;
        check_config(steps > 0, "steps", "must be > 0");
        check_config(!seeds.empty(), "seeds", "must name at least one seed");
        for (std::size_t i = 0; i < seeds.size(); ++i)
            for (std::size_t k = 0; k < i; ++k) check_config(seeds[i] != seeds[k], "seeds", "must not repeat a seed (each has its own folder)");
        check_config(eval_every > 0, "eval_every", "must be > 0");
        check_config(eval_episodes > 0 && final_episodes > 0, "eval_episodes", "and final_episodes must be > 0");
        check_config(std::isfinite(baseline) && baseline > 0, "baseline", "must be a positive number of metres");
        check_config(!out.empty(), "out", "must name a folder");
        check_config(agent.n_envs > 0, "agent.n_envs", "must be > 0");
        check_config(agent.ppo.n_steps > 0 && agent.ppo.batch_size > 0 && agent.ppo.n_epochs > 0, "agent.ppo",
                     "n_steps, batch_size and n_epochs must be > 0");
    }
    std::string label() const
    {
        return extractor + " / " + architecture + " / " + preset + " / " + terrain + " " + std::to_string(resolution) + "px / " +
               (symmetric ? "symmetric " : "asymmetric ") + std::to_string(baseline).substr(0, 4) + " m";
    }
};

struct Summary {  // mean and std over episodes
    double reward = 0, reward_sd = 0, progress = 0, progress_sd = 0, success = 0, collision = 0;
    std::size_t episodes = 0;
};
// Where one (setup, seed) run lives: <out>/seed_<n>/ (checkpoint.bin, log.jsonl, result.json).
inline std::filesystem::path seed_dir(const std::filesystem::path& out, std::uint64_t seed)
{
    return out / ("seed_" + std::to_string(seed));
}

inline Summary summarize(const std::vector<rl::NavEpisode>& eps)
{
    Summary s;
    s.episodes = eps.size();
    if (eps.empty()) return s;
    const double n = double(eps.size());
    for (const auto& e : eps) s.reward += e.episode_return / n, s.progress += e.progress / n, s.success += e.success / n, s.collision += e.collision / n;
    for (const auto& e : eps)
        s.reward_sd += (e.episode_return - s.reward) * (e.episode_return - s.reward) / n,
            s.progress_sd += (e.progress - s.progress) * (e.progress - s.progress) / n;
    s.reward_sd = std::sqrt(s.reward_sd);
    s.progress_sd = std::sqrt(s.progress_sd);
    return s;
}
inline Json to_json(const Summary& s)
{
    return {{"episodes", s.episodes}, {"reward", s.reward},     {"reward_std", s.reward_sd}, {"progress", s.progress},
            {"progress_std", s.progress_sd}, {"success_rate", s.success}, {"collision_rate", s.collision}};
}

// Mission progress against steps: mean line, +-1 std band, one colour per curve (Figs. 6, 9, 11).
struct Curve {
    std::string name;
    std::vector<double> steps, mean, sd;
};
// Writes <path>.png and <path>.svg.
inline void plot_progress(const std::vector<Curve>& curves, double max_steps, const std::filesystem::path& path)
{
    io::Plot plot{.title = "Evaluation mission progress (mean ± std over seeds)", .x_label = "environment steps",
                  .y_label = "mission progress (%)", .x_min = 0, .x_max = std::max(max_steps, 1.0), .y_min = 0, .y_max = 100};
    for (const auto& cv : curves) {
        io::Series s{.label = cv.name, .x = cv.steps, .marker_size = 3};
        for (std::size_t k = 0; k < cv.mean.size(); ++k) s.y.push_back(100 * cv.mean[k]), s.y_std.push_back(100 * cv.sd[k]);
        plot.add_series(std::move(s));
    }
    plot.write_png(std::filesystem::path(path).replace_extension(".png"));
    plot.write_svg(std::filesystem::path(path).replace_extension(".svg"));
}

// Every whole line of a seed's log.jsonl, parsed; a line cut short when a run was stopped is skipped
// (the checkpoint, not the log, is what resumes).
inline std::vector<Json> read_log(const std::filesystem::path& file)
{
    std::vector<Json> entries;
    std::ifstream f(file);
    for (std::string line; std::getline(f, line);) {
        try {
            entries.push_back(io::parse_json(line, file.string()));
        } catch (const io::Error&) {
        }
    }
    return entries;
}

// Training curves from each seed's log.jsonl: episode reward and auxiliary loss against steps.
inline void plot_training(const std::string& out, const std::vector<std::uint64_t>& seeds)
{
    io::Plot reward{.title = "Training episode reward", .x_label = "environment steps", .y_label = "mean episode reward"};
    io::Plot aux{.title = "Auxiliary task loss", .x_label = "environment steps", .y_label = "auxiliary loss"};
    bool any_aux = false;
    for (std::uint64_t seed : seeds) {
        io::Series r{.label = "seed " + std::to_string(seed)}, a{.label = "seed " + std::to_string(seed)};
        for (const Json& j : read_log(seed_dir(out, seed) / "log.jsonl")) {
            if (j.value("type", "") != "train") continue;
            const double steps = j["steps"].template get<double>();
            r.x.push_back(steps), r.y.push_back(j["mean_return"].is_number() ? j["mean_return"].template get<double>() : NAN);
            a.x.push_back(steps), a.y.push_back(j["aux_loss"].is_number() ? j["aux_loss"].template get<double>() : NAN);
            any_aux = any_aux || std::isfinite(a.y.back());
        }
        reward.add_series(std::move(r));
        aux.add_series(std::move(a));
    }
    const std::filesystem::path dir(out);
    reward.write_png(dir / "reward.png"), reward.write_svg(dir / "reward.svg");
    if (any_aux) aux.write_png(dir / "aux_loss.png"), aux.write_svg(dir / "aux_loss.svg");
}

// Top view of evaluation episodes on their maps (Fig. 8): the first map's obstacles and walls, and
// every episode flown on it; the start green, a crash black, the success line yellow.
template <class Env>
void plot_top_view(const typename Env::Params& params, std::uint64_t eval_seed, const std::vector<rl::NavEpisode>& eps,
                   const std::filesystem::path& path)
{
    typename Env::Params p = params;
    p.evaluation = true;
    Env env(p);
    env.reset(Rng(eval_seed).split(0));
    const auto& world = env.episode().world;
    io::Plot plot{.title = "Final evaluation trajectories (top view)", .x_label = "x (m)", .y_label = "y (m)",
                  .x_min = -6, .x_max = 42, .y_min = -15, .y_max = 15};  // room below the wall for the scale bar
    plot.equal_aspect = true;
    plot.grid = false;
    plot.legend = io::LegendPlace::outside;
    plot.scale_bar = 5;
    plot.scale_bar_label = "5 m";
    const auto& bb = world.bounds;
    plot.add_series({.label = "walls", .x = {bb.x_min, bb.x_max, bb.x_min, bb.x_min, bb.x_max}, .y = {bb.y_min, bb.y_min, NAN, bb.y_max, bb.y_max},
                     .colour = io::Rgb{60, 60, 60}, .line_width = 3});
    io::Circles obstacles{.label = "obstacles (map of episode 1)", .colour = io::Rgb{200, 40, 30}};
    for (const auto& o : world.obstacles) obstacles.x.push_back(o.centre.x()), obstacles.y.push_back(o.centre.y()), obstacles.radius.push_back(o.radius);
    plot.add_circles(std::move(obstacles));
    plot.add_series({.label = "success line", .x = {p.success_x, p.success_x}, .y = {-12, 12}, .colour = io::Rgb{230, 180, 0}});
    // Only episode 0 flies this map; later episodes use other maps, so draw episode 0 boldly and the rest thin.
    io::Series first{.label = "episode 1 (this map)", .colour = io::Rgb{20, 60, 220}, .line_width = 2};
    io::Series others{.label = "other episodes (other maps)", .colour = io::Rgb{150, 170, 230}, .line_width = 1};
    io::Series start{.label = "start", .colour = io::Rgb{0, 160, 0}, .line_width = 0, .marker_size = 4};
    io::Series crash{.label = "crash", .colour = io::Rgb{0, 0, 0}, .line_width = 0, .marker_size = 4};
    for (std::size_t k = 0; k < eps.size(); ++k) {
        io::Series& s = k == 0 ? first : others;
        for (const auto& q : eps[k].path) s.x.push_back(q[0]), s.y.push_back(q[1]);
        s.x.push_back(NAN), s.y.push_back(NAN);
        if (eps[k].path.empty()) continue;
        start.x.push_back(eps[k].path.front()[0]), start.y.push_back(eps[k].path.front()[1]);
        if (eps[k].collision) crash.x.push_back(eps[k].path.back()[0]), crash.y.push_back(eps[k].path.back()[1]);
    }
    if (eps.size() > 1) plot.add_series(std::move(others));
    plot.add_series(std::move(first));
    plot.add_series(std::move(start));
    if (!crash.x.empty()) plot.add_series(std::move(crash));
    plot.add_series({.label = "goal", .x = {env.episode().goal.x()}, .y = {env.episode().goal.y()}, .colour = io::Rgb{230, 140, 0},
                     .line_width = 0, .marker_size = 6});
    plot.write_png(std::filesystem::path(path).replace_extension(".png"), 1400, 700);  // about the map's aspect with the legend beside it
    plot.write_svg(std::filesystem::path(path).replace_extension(".svg"), 1050, 525);
}

// What one seed produced. `finished`: trained to cfg.steps and evaluated; otherwise it stopped at its
// deadline after a checkpoint, and a re-run resumes it. A finished seed leaves result.json, so a later
// run (another study, or the report of a sharded one) reads it instead of training again.
struct SeedResult {
    std::vector<double> eval_steps, eval_progress, eval_reward;
    std::vector<rl::NavEpisode> final_episodes;
    Json masked = Json::object();
    double seconds = 0;  // training wall time, summed over every sitting
    bool resumed = false;
    bool finished = false;
};
inline Json to_json(const SeedResult& r)
{
    Json eps = Json::array();
    for (const auto& e : r.final_episodes) {
        Json path = Json::array();
        for (const auto& p : e.path) path.push_back({p[0], p[1], p[2]});
        eps.push_back({{"return", e.episode_return}, {"progress", e.progress}, {"success", e.success}, {"collision", e.collision},
                       {"steps", e.steps}, {"path", path}});
    }
    return {{"eval_steps", r.eval_steps}, {"eval_progress", r.eval_progress}, {"eval_reward", r.eval_reward}, {"final_episodes", eps},
            {"masked", r.masked}, {"seconds", r.seconds}, {"finished", r.finished}};
}
inline SeedResult seed_result_from_json(const Json& j)
{
    SeedResult r;
    r.eval_steps = j.at("eval_steps").get<std::vector<double>>();
    r.eval_progress = j.at("eval_progress").get<std::vector<double>>();
    r.eval_reward = j.at("eval_reward").get<std::vector<double>>();
    for (const auto& e : j.at("final_episodes")) {
        rl::NavEpisode ep;
        ep.episode_return = e.at("return").get<double>();
        ep.progress = e.at("progress").get<double>();
        ep.success = e.at("success").get<bool>();
        ep.collision = e.at("collision").get<bool>();
        ep.steps = e.at("steps").get<std::size_t>();
        for (const auto& p : e.at("path")) ep.path.push_back({p[0].get<float>(), p[1].get<float>(), p[2].get<float>()});
        r.final_episodes.push_back(std::move(ep));
    }
    r.masked = j.at("masked");
    r.seconds = j.at("seconds").get<double>();
    r.finished = j.at("finished").get<bool>();
    return r;
}

// The rollout's thread pool: every thread but the asynchronous auxiliary trainer's own.
inline std::size_t rollout_threads(const RunConfig& cfg, bool auxiliary)
{
    const std::size_t all = cfg.threads ? cfg.threads : default_thread_count();
    const bool async = auxiliary && cfg.agent.aux_schedule == "async";
    return async && all > cfg.agent.aux_threads ? all - cfg.agent.aux_threads : async ? 1 : all;
}

// The data-parallel groups of one agent (one process by default): the rollout's, and the auxiliary
// trainer's (the same ranks; a communicator of its own, since its thread runs beside the rollout's).
struct Ranks {
    DataParallel rollout, aux;
};

// Everything besides tensors that the checkpoint carries: the agent's fixed-size state rides in the
// optimizer slot of io::save_checkpoint (named spans), the env replay logs in blobs.
template <class Agent>
struct StateView {
    Agent& agent;
    template <class F>
    void visit_state(F&& f) { agent.visit_state(f); }
};

// One seed of one setup in <cfg.out>/seed_<seed>/: trains (resuming its checkpoint), evaluates every
// eval_every steps, and at the end runs the final and masked evaluations and writes result.json. With
// a deadline it stops after the first checkpoint past it (finished = false). Data parallel (`ranks`
// of several processes): every rank steps its share of the environments of one agent (rl::NavPpo::
// distribute), rank 0 alone evaluates, decides when time is up and writes; the others return an
// empty result.
template <class Env, class Extractor, class Printer>
SeedResult run_seed(const RunConfig& cfg, const typename Env::Params& env_params, std::uint64_t seed, ThreadPool& pool, Printer&& print,
                    std::optional<std::chrono::steady_clock::time_point> deadline = std::nullopt, const Ranks& ranks = {})
{
    const DataParallel& group = ranks.rollout;
    using Agent = rl::NavPpo<Env, Extractor>;
    namespace fs = std::filesystem;
    const fs::path dir = seed_dir(cfg.out, seed);
    const fs::path result_path = dir / "result.json";
    if (cfg.resume && fs::exists(result_path)) {
        SeedResult done = seed_result_from_json(io::read_json(result_path));
        done.resumed = true;
        print("seed " + std::to_string(seed) + ": finished earlier, read " + result_path.string() + "\n");
        return done;
    }
    const bool writer = group.root();
    if (writer) fs::create_directories(dir);
    auto agent = std::make_unique<Agent>(cfg.agent, env_params, seed, cfg.steps, &pool);
    agent->set_lr_horizon(cfg.steps);
    if (group.distributed()) agent->distribute(group, ranks.aux);
    SeedResult res;
    double seconds_before = 0;
    std::vector<std::string> log_lines;
    const fs::path ckpt = dir / "checkpoint.bin", log_path = dir / "log.jsonl";
    if (cfg.resume && fs::exists(ckpt)) {
        StateView<Agent> sv{*agent};
        const auto extras = io::load_checkpoint(ckpt, *agent, sv);
        agent->load_blobs(extras.blobs);
        for (const auto& l : extras.metadata.at("log")) log_lines.push_back(l.template get<std::string>());
        for (const auto& e : extras.metadata.at("evals")) {
            res.eval_steps.push_back(e[0]);
            res.eval_progress.push_back(e[1]);
            res.eval_reward.push_back(e[2]);
        }
        if (extras.metadata.contains("seconds")) seconds_before = extras.metadata.at("seconds").template get<double>();
        res.resumed = true;
        if (writer) print("seed " + std::to_string(seed) + ": resumed at step " + std::to_string(agent->steps()) + " from " + ckpt.string() + "\n");
    }
    auto write_log = [&] {
        if (!writer) return;
        std::string text;
        for (const auto& l : log_lines) text += l + "\n";
        io::write_file_atomic(log_path, text);
    };
    auto evaluate = [&] {
        const auto s = summarize(agent->evaluate(cfg.eval_episodes, cfg.eval_seed));
        res.eval_steps.push_back(double(agent->steps()));
        res.eval_progress.push_back(s.progress);
        res.eval_reward.push_back(s.reward);
        Json j = {{"type", "eval"}, {"steps", agent->steps()}};
        j.update(to_json(s));
        log_lines.push_back(j.dump());
        return s;
    };
    if (agent->steps() == 0 && writer) evaluate();
    const auto t0 = std::chrono::steady_clock::now();
    double last_return = NAN, last_aux = NAN;
    std::uint64_t next_eval = (agent->steps() / cfg.eval_every + 1) * cfg.eval_every;
    std::uint64_t rollouts = 0;
    Progress bar(stdout, cfg.steps, {.quiet = !cfg.progress || !writer}, agent->steps());
    while (agent->steps() < cfg.steps) {
        agent->rollout([&](std::uint64_t steps) {
            if (!bar.due()) return;
            char extra[96], ret[32], aux[32];
            std::snprintf(ret, sizeof ret, std::isfinite(last_return) ? "%.2f" : "-", last_return);  // no episode ended yet
            std::snprintf(aux, sizeof aux, std::isfinite(last_aux) ? "%.4f" : "-", last_aux);
            std::snprintf(extra, sizeof extra, "episode reward %s  aux loss %s", ret, aux);
            bar.show(steps, extra);
        });
        agent->update();
        ++rollouts;
        const auto& st = agent->stats();
        if (std::isfinite(st.mean_return)) last_return = st.mean_return;
        if (std::isfinite(st.aux_loss)) last_aux = st.aux_loss;
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        Json j = {{"type", "train"}, {"steps", st.steps}, {"updates", st.updates}, {"seconds", secs}, {"episodes", st.episodes},
                  {"mean_return", std::isfinite(st.mean_return) ? Json(st.mean_return) : Json()},
                  {"mean_progress", std::isfinite(st.mean_progress) ? Json(st.mean_progress) : Json()},
                  {"success_rate", std::isfinite(st.success_rate) ? Json(st.success_rate) : Json()},
                  {"aux_loss", std::isfinite(st.aux_loss) ? Json(st.aux_loss) : Json()}, {"policy_loss", st.policy_loss},
                  {"value_loss", st.value_loss}, {"entropy", st.entropy}, {"approx_kl", st.approx_kl}, {"clip_fraction", st.clip_fraction}};
        log_lines.push_back(j.dump());
        if (writer && (agent->steps() >= next_eval || agent->steps() >= cfg.steps)) {
            const auto s = evaluate();
            bar.interrupt();
            char line[200];
            std::snprintf(line, sizeof line, "seed %llu: eval at %llu steps: reward %.2f +- %.2f, progress %.1f%% +- %.1f%%, success %.0f%%\n",
                          (unsigned long long)seed, (unsigned long long)agent->steps(), s.reward, s.reward_sd, 100 * s.progress,
                          100 * s.progress_sd, 100 * s.success);
            print(line);
            while (next_eval <= agent->steps()) next_eval += cfg.eval_every;
        }
        bool out_of_time = deadline && std::chrono::steady_clock::now() >= *deadline;
        if (group.distributed()) group.broadcast(&out_of_time, sizeof out_of_time);  // rank 0's clock decides for all
        if (writer && ((cfg.checkpoint_every && rollouts % cfg.checkpoint_every == 0) || agent->steps() >= cfg.steps || out_of_time)) {
            const double secs_all = seconds_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            io::CheckpointExtras extras;
            extras.metadata = {{"program", "train_navigation"}, {"config", io::to_json(cfg)}, {"seed", seed}, {"steps", agent->steps()},
                               {"seconds", secs_all}};
            extras.metadata["log"] = log_lines;
            Json evals = Json::array();
            for (std::size_t k = 0; k < res.eval_steps.size(); ++k) evals.push_back({res.eval_steps[k], res.eval_progress[k], res.eval_reward[k]});
            extras.metadata["evals"] = evals;
            agent->save_blobs(extras.blobs);
            StateView<Agent> sv{*agent};
            io::save_checkpoint(ckpt, *agent, sv, extras);
        }
        write_log();
        if (out_of_time && agent->steps() < cfg.steps) {
            res.seconds = seconds_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            bar.interrupt();
            if (writer)
                print("seed " + std::to_string(seed) + ": time budget spent at step " + std::to_string(agent->steps()) +
                      "; checkpointed, a re-run with the same --out resumes\n");
            return res;
        }
    }
    res.seconds = seconds_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!writer) return res;
    res.final_episodes = agent->evaluate(cfg.final_episodes, cfg.eval_seed, {}, true);
    if (cfg.masked) {
        res.masked["image"] = to_json(summarize(agent->evaluate(cfg.final_episodes, cfg.eval_seed, {rl::NavMask::Kind::image, 0})));
        static constexpr const char* names[10] = {"x_t", "y_t", "z_t", "v_x", "v_y", "v_z", "w_z", "x_g", "y_g", "z_g"};
        for (std::size_t i = 0; i < Env::nav_dim; ++i)
            res.masked[names[i]] = to_json(summarize(agent->evaluate(cfg.final_episodes, cfg.eval_seed, {rl::NavMask::Kind::nav, i})));
    }
    res.finished = true;
    io::write_file_atomic(result_path, to_json(res).dump() + "\n");
    return res;
}

// Loads every checkpoint a resumed run would load, into a fresh agent, so a config that does not fit
// an existing --out fails before config.json (or anything else) is rewritten.
template <class Env, class Extractor>
void check_resume(const RunConfig& cfg, const typename Env::Params& env_params, ThreadPool& pool, const Ranks& ranks)
{
    using Agent = rl::NavPpo<Env, Extractor>;
    if (!cfg.resume) return;
    for (std::uint64_t seed : cfg.seeds) {
        const auto dir = seed_dir(cfg.out, seed);
        const auto ckpt = dir / "checkpoint.bin";
        if (std::filesystem::exists(dir / "result.json") || !std::filesystem::exists(ckpt)) continue;  // as run_seed decides
        auto agent = std::make_unique<Agent>(cfg.agent, env_params, seed, cfg.steps, &pool);
        if (ranks.rollout.distributed()) agent->distribute(ranks.rollout, ranks.aux);  // the checkpoint holds every rank's environments
        StateView<Agent> sv{*agent};
        (void)io::load_checkpoint(ckpt, *agent, sv);
    }
}

// All seeds, then the report: report.json, report.md (the table row), progress.png, top_view.png.
// Data parallel (`ranks`, see run_seed): rank 0 writes everything; the other ranks return null.
template <class Env, class Extractor, class Printer>
Json run(const RunConfig& cfg, Printer&& print, const Ranks& ranks = {})
{
    const DataParallel& group = ranks.rollout;
    namespace fs = std::filesystem;
    cfg.validate();
    typename Env::Params p = cfg.env;
    if constexpr (Env::terrain == sim::Terrain::outdoor) {
        if (cfg.env.poisson_radius_min == sim::NavEnvParams{}.poisson_radius_min) {  // defaults: switch to the outdoor radii
            const auto o = sim::NavEnvParams::outdoor();
            p.poisson_radius_min = o.poisson_radius_min, p.poisson_radius_max = o.poisson_radius_max,
            p.poisson_radius_evaluation = o.poisson_radius_evaluation;
        }
    }
    p.baseline = cfg.baseline;
    if (cfg.symmetric) p.left_camera[1] = cfg.baseline / 2;  // left at +B/2, right B to its right (-B/2)
    p.render_right = Extractor::trained_by_rl ? false : cfg.extractor == "view_synthesis";
    ThreadPool pool(rollout_threads(cfg, rl::NavPpo<Env, Extractor>::auxiliary));
    check_resume<Env, Extractor>(cfg, p, pool, ranks);
    const bool writer = group.root();
    if (writer) {
        fs::create_directories(cfg.out);
        io::save_config(cfg, fs::path(cfg.out) / "config.json");
        print("train_navigation: " + cfg.label() + ", " + std::to_string(Extractor::feature_size) + " image features + " +
              std::to_string(Env::nav_dim) + " nav, " + std::to_string(cfg.steps) + " steps x " + std::to_string(cfg.seeds.size()) +
              " seeds, " + std::to_string(cfg.agent.n_envs) + " envs x " + std::to_string(group.size) + " ranks, " +
              std::to_string(pool.size()) + " threads\n");
    }
    std::vector<SeedResult> results;
    std::vector<rl::NavEpisode> all_final;
    for (std::uint64_t seed : cfg.seeds) {
        results.push_back(run_seed<Env, Extractor>(cfg, p, seed, pool, print, std::nullopt, ranks));
        all_final.insert(all_final.end(), results.back().final_episodes.begin(), results.back().final_episodes.end());
    }
    if (!writer) return Json();
    // Mean and std over seeds at each evaluation step (the curves share their steps).
    Curve curve{cfg.extractor, {}, {}, {}};
    const std::size_t points = results.front().eval_steps.size();
    for (std::size_t k = 0; k < points; ++k) {
        double m = 0, v = 0, n = 0;
        for (const auto& r : results)
            if (k < r.eval_progress.size()) m += r.eval_progress[k], n += 1;
        m /= n;
        for (const auto& r : results)
            if (k < r.eval_progress.size()) v += (r.eval_progress[k] - m) * (r.eval_progress[k] - m) / n;
        curve.steps.push_back(results.front().eval_steps[k]);
        curve.mean.push_back(m);
        curve.sd.push_back(std::sqrt(v));
    }
    plot_progress({curve}, double(cfg.steps), fs::path(cfg.out) / "progress.png");
    plot_top_view<Env>(p, cfg.eval_seed, results.front().final_episodes, fs::path(cfg.out) / "top_view.png");
    plot_training(cfg.out, cfg.seeds);
    const Summary fin = summarize(all_final);
    char row[512];
    std::snprintf(row, sizeof row, "| %s | %.1f ± %.1f | %.1f%% ± %.1f%% | %.1f%% |", cfg.label().c_str(), fin.reward, fin.reward_sd,
                  100 * fin.progress, 100 * fin.progress_sd, 100 * fin.success);
    std::string md = "# train_navigation report\n\n" + std::string("Run: ") + cfg.label() + ", " + std::to_string(cfg.steps) +
                     " steps per seed, seeds";
    for (auto s : cfg.seeds) md += " " + std::to_string(s);
    md += ". Final evaluation: " + std::to_string(fin.episodes) + " deterministic episodes on the fixed evaluation maps.\n\n";
    md += "| setup | reward (mean ± std) | mission progress (mean ± std) | success rate |\n|---|---|---|---|\n" + std::string(row) + "\n";
    Json masked = Json::object();
    if (cfg.masked) {
        md += "\nMasked evaluation (Tables IV and VIII), first seed:\n\n| masked | reward | mission progress | success rate |\n|---|---|---|---|\n";
        for (const auto& item : results.front().masked.items()) {
            const std::string name = item.key();
            const Json& s = item.value();
            char r2[256];
            std::snprintf(r2, sizeof r2, "| %s | %.1f ± %.1f | %.1f%% ± %.1f%% | %.1f%% |\n", name.c_str(), s["reward"].template get<double>(),
                          s["reward_std"].template get<double>(), 100 * s["progress"].template get<double>(), 100 * s["progress_std"].template get<double>(),
                          100 * s["success_rate"].template get<double>());
            md += r2;
        }
        masked = results.front().masked;
    }
    md += "\nFigures (each also as .svg): progress.png (evaluation mission progress against steps, mean ± std over seeds), top_view.png "
          "(final evaluation trajectories; bold: the first evaluation map, whose obstacles are drawn), reward.png and aux_loss.png "
          "(training episode reward and auxiliary loss per seed).\n";
    Json seeds = Json::array();
    for (std::size_t i = 0; i < results.size(); ++i) {
        Json c = Json::array();
        for (std::size_t k = 0; k < results[i].eval_steps.size(); ++k) c.push_back({results[i].eval_steps[k], results[i].eval_progress[k], results[i].eval_reward[k]});
        seeds.push_back({{"seed", cfg.seeds[i]}, {"seconds", results[i].seconds}, {"resumed", results[i].resumed}, {"evals", c},
                         {"final", to_json(summarize(results[i].final_episodes))}});
    }
    Json report = {{"program", "train_navigation"}, {"setup", cfg.label()}, {"config", io::to_json(cfg)},
                   {"feature_size", Extractor::feature_size}, {"threads", pool.size()}, {"mpi_ranks", group.size}, {"final", to_json(fin)},
                   {"masked_first_seed", masked}, {"seeds", seeds}, {"markdown_row", row},
                   {"curve", {{"steps", curve.steps}, {"progress_mean", curve.mean}, {"progress_std", curve.sd}}}};
    io::write_file_atomic(fs::path(cfg.out) / "report.json", report.dump(2) + "\n");
    io::write_file_atomic(fs::path(cfg.out) / "report.md", md);
    print("final: " + std::string(row) + "\nwrote " + cfg.out + "/{report.json, report.md, progress.png, top_view.png, reward.png, aux_loss.png (and .svg), seed_*/log.jsonl, seed_*/checkpoint.bin}\n");
    return report;
}

}  // namespace nav_run
