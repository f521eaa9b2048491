// examples/make_stereo_dataset.cpp: the AvoidBench-outdoor-like stereo dataset of the thesis's
// Table III (224x224, baselines 0.5 m and 1.0 m, 20,000 training and 4,000 test pairs); --scene=indoor
// makes the same from the warehouse world instead (stereo benches want both kinds of texture).
//
// Camera poses follow flight-like paths (spawn line to goal line, weaving, 1.5-4 m high, yawing
// and slightly pitching) through outdoor (or indoor) worlds generated per group of `pairs_per_scene` pairs, and
// never start inside an obstacle. Each baseline becomes one dataset folder in the layout of
// docs/CONVENTIONS.md ("Stereo dataset folder"): <out>/baseline_0.50m/{manifest.json, train/, test/}.
// Every pair is a pure function of (seed, split, index), so the run resumes: files already there are
// kept (they are written atomically, so a file that exists is complete) and only missing ones are made.
//   make_stereo_dataset                                   # the full thesis set under data/stereo
//   make_stereo_dataset --train=200 --test=40 --out=/tmp/stereo --baselines=[0.5]
#include "cli.hpp"
#include "progress.hpp"

#include "parallax/core/random.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/io/atomic_file.hpp"
#include "parallax/io/json_config.hpp"
#include "parallax/io/png.hpp"
#include "parallax/io/read_file.hpp"
#include "parallax/render/rasterizer.hpp"
#include "parallax/render/scenes.hpp"
#include "parallax/render/stereo.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <optional>
#include <thread>

using namespace parallax;
namespace fs = std::filesystem;

struct DatasetConfig {
    std::uint64_t seed = 2023;
    std::size_t train = 20000, test = 4000;
    std::vector<double> baselines{0.5, 1.0};
    int size = 224;
    double hfov = 91.0;  // AvoidBench outdoor, thesis era
    std::size_t pairs_per_scene = 50;
    bool supersample = true;
    std::size_t threads = 0;  // 0: PARALLAX_NUM_THREADS or every core
    std::string out = "data/stereo";
    std::string scene = "outdoor";  // or "indoor"
    template <class V>
    void fields(V& v)
    {
        v("seed", seed), v("train", train), v("test", test), v("baselines", baselines), v("size", size), v("hfov", hfov);
        v("pairs_per_scene", pairs_per_scene), v("supersample", supersample), v("threads", threads), v("out", out);
        v("scene", scene);
    }
    // Checked right after parsing, before any folder or file is made (pairs_per_scene = 0 divides by zero).
    void validate() const
    {
        io::check_config(scene == "outdoor" || scene == "indoor", "scene", "must be outdoor or indoor");
        io::check_config(train + test > 0, "train", "and test must not both be 0");
        io::check_config(size > 0 && size <= 4096, "size", "must be in 1..4096 pixels");
        io::check_config(std::isfinite(hfov) && hfov > 0 && hfov < 180, "hfov", "must be in (0, 180) degrees");
        io::check_config(pairs_per_scene > 0, "pairs_per_scene", "must be > 0");
        io::check_config(!baselines.empty(), "baselines", "must list at least one baseline");
        for (const double b : baselines) io::check_config(std::isfinite(b) && b > 0, "baselines", "must be positive numbers of metres");
        io::check_config(!out.empty(), "out", "must name a folder");
    }
};

struct Pose {
    Eigen::Quaternionf body_rotation;
    Eigen::Vector3f body_position;
};

// Pose k of one scene's path: spawn (-1.8, y0) to goal (32, y1) with a weave; clear of obstacles.
Pose path_pose(const render::World& w, Rng path, std::size_t k, std::size_t n)
{
    const float y0 = path.uniform(-8.f, 8.f), y1 = path.uniform(-6.f, 6.f);
    const float amp = path.uniform(0.5f, 3.f), freq = path.uniform(0.5f, 2.f), phase = path.uniform(0.f, 6.3f);
    const float z0 = path.uniform(1.5f, 4.f), z1 = path.uniform(1.5f, 4.f);
    Rng r = path.split(k);
    for (int attempt = 0;; ++attempt) {
        const float t = (float(k) + r.uniform()) / float(n);
        const float x = -1.8f + 33.8f * t;
        const float weave = amp * std::sin(6.2832f * freq * t + phase);
        float y = y0 + (y1 - y0) * t + weave + (attempt ? r.uniform(-2.f, 2.f) : 0.f);
        if (w.bounds.walls) y = std::clamp(y, w.bounds.y_min + 1.f, w.bounds.y_max - 1.f);  // the weave may reach the walls
        const float z = z0 + (z1 - z0) * t + 0.3f * std::sin(9.f * t + phase);
        // Heading along the path's tangent plus a look-around, slight pitch and roll.
        const float dydx = ((y1 - y0) + amp * 6.2832f * freq * std::cos(6.2832f * freq * t + phase)) / 33.8f;
        const float yaw = std::atan(dydx) + r.uniform(-0.35f, 0.35f);
        const Eigen::Quaternionf q = Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()) *
                                     Eigen::AngleAxisf(r.uniform(-0.08f, 0.08f), Eigen::Vector3f::UnitY()) *
                                     Eigen::AngleAxisf(r.uniform(-0.05f, 0.05f), Eigen::Vector3f::UnitX());
        const Eigen::Vector3f p(x, y, z);
        bool clear = true;
        for (const auto& o : w.obstacles) {
            const float margin = o.radius + 0.4f;
            if (o.kind == render::Obstacle::Kind::sphere) clear &= (p - o.centre).norm() > margin;
            else clear &= !(Eigen::Vector2f(p.x() - o.centre.x(), p.y() - o.centre.y()).norm() < margin && p.z() < o.centre.z() + o.height + 0.4f);
        }
        if (clear || attempt > 50) return {q, p};
    }
}

// One world per group of pairs, a pure function of the rng.
render::World make_world(const DatasetConfig& cfg, Rng& rng)
{
    if (cfg.scene == "indoor") return render::make_indoor(render::IndoorParams::training(rng), rng);
    return render::make_outdoor(render::OutdoorParams::training(rng), rng);
}

int main(int argc, char** argv)
{
    DatasetConfig cfg;
    const auto args = cli::parse(cfg, argc, argv,
                                 {"make_stereo_dataset",
                                  "renders the thesis's Table III stereo datasets (AvoidBench-outdoor-like, or --scene=indoor):\n"
                                  "one folder per baseline, <out>/baseline_0.50m/{manifest.json, train/, test/} (docs/CONVENTIONS.md).\n"
                                  "Resumable: pairs already on disk are kept.",
                                  "make_stereo_dataset --train=200 --test=40 --out=/tmp/stereo --baselines=[0.5]"});
    if (cfg.scene != "outdoor" && cfg.scene != "indoor") {
        std::fprintf(stderr, "make_stereo_dataset: --scene must be outdoor or indoor, not '%s'\n", cfg.scene.c_str());
        return 1;
    }
    ThreadPool pool(cfg.threads ? cfg.threads : default_thread_count());
    const auto k = render::Intrinsics::from_hfov(cfg.size, cfg.size, float(cfg.hfov));
    const std::size_t counts[2] = {cfg.train, cfg.test};
    const char* names[2] = {"train", "test"};
    for (const double baseline : cfg.baselines) {
        char folder[64];
        std::snprintf(folder, sizeof folder, "baseline_%.2fm", baseline);
        const fs::path root = fs::path(cfg.out) / folder;
        const auto rig = render::StereoRig::asymmetric(k, float(baseline), Eigen::Vector3f::Zero());
        // The manifest first: it is a function of the config alone. A different one already there means
        // the files belong to other settings, so they are not mixed.
        io::Json m = {{"format", "parallax-stereo-v1"}, {"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy},
                      {"cx", k.cx}, {"cy", k.cy}, {"seed", cfg.seed}, {"hfov_degrees", cfg.hfov},
                      {"pixel_centres", "integer"}, {"pose", "left camera, world from camera (x right, y down, z forward)"},
                      {"splits", {{"train", cfg.train}, {"test", cfg.test}}}, {"pairs_per_scene", cfg.pairs_per_scene},
                      {"supersample", cfg.supersample}, {"scene", cfg.scene}};
        std::vector<std::vector<Pose>> poses(2);
        for (int s = 0; s < 2; ++s) {
            poses[s].resize(counts[s]);
            const std::size_t scenes = (counts[s] + cfg.pairs_per_scene - 1) / cfg.pairs_per_scene;
            pool.parallel_for(scenes, [&](std::size_t a, std::size_t b) {
                for (std::size_t sc = a; sc < b; ++sc) {
                    Rng rng = Rng(cfg.seed).split(std::uint64_t(s)).split(sc);
                    const render::World w = make_world(cfg, rng);
                    const Rng path = rng.split(1);
                    for (std::size_t i = sc * cfg.pairs_per_scene; i < std::min(counts[s], (sc + 1) * cfg.pairs_per_scene); ++i)
                        poses[s][i] = path_pose(w, path, i - sc * cfg.pairs_per_scene, cfg.pairs_per_scene);
                }
            });
        }
        io::Json pairs = io::Json::array();
        for (int s = 0; s < 2; ++s)
            for (std::size_t i = 0; i < counts[s]; ++i) {
                const auto cam = rig.left(poses[s][i].body_rotation, poses[s][i].body_position);
                const Eigen::Quaternionf q(cam.rotation);
                char id[32];
                std::snprintf(id, sizeof id, "%06zu", i);
                pairs.push_back({{"split", names[s]}, {"id", id}, {"baseline", baseline},
                                 {"position", {cam.position.x(), cam.position.y(), cam.position.z()}},
                                 {"quaternion", {q.w(), q.x(), q.y(), q.z()}}});
            }
        m["pairs"] = pairs;
        const std::string text = m.dump(1) + "\n";
        if (fs::exists(root / "manifest.json")) {  // same settings (counts may grow or shrink), or refuse
            const auto bytes = io::read_file(root / "manifest.json");
            io::Json old, now = m;
            try {
                old = io::parse_json(std::string_view(bytes.data(), bytes.size()), (root / "manifest.json").string());
            } catch (const io::Error&) {  // unreadable (or nested past the bound): not this dataset
                old = nullptr;
            }
            for (auto* j : {&old, &now})
                if (j->is_object()) j->erase("pairs"), j->erase("splits");
            if (old != now) {
                std::fprintf(stderr, "make_stereo_dataset: %s holds a dataset made with other settings; choose another --out\n", root.c_str());
                return 1;
            }
        }
        for (const char* s : names)
            for (const char* kind : {"left", "right", "depth"}) fs::create_directories(root / s / kind);
        io::write_file_atomic(root / "manifest.json", text);

        std::atomic<std::size_t> done{0}, made{0};
        const std::size_t total = cfg.train + cfg.test;
        std::exception_ptr failure;
        std::thread worker([&] {
          try {
            for (int s = 0; s < 2; ++s) {
                const std::size_t scenes = (counts[s] + cfg.pairs_per_scene - 1) / cfg.pairs_per_scene;
                pool.parallel_for(scenes, [&](std::size_t a, std::size_t b) {
                    render::RenderTarget left, right;
                    io::Image8 img{std::size_t(k.width), std::size_t(k.height), 3, {}};
                    io::Image16 depth{std::size_t(k.width), std::size_t(k.height), 1, {}};
                    for (std::size_t sc = a; sc < b; ++sc) {
                        std::optional<render::World> world;  // built only if a pair of this scene is missing
                        for (std::size_t i = sc * cfg.pairs_per_scene; i < std::min(counts[s], (sc + 1) * cfg.pairs_per_scene); ++i) {
                            char id[32];
                            std::snprintf(id, sizeof id, "%06zu.png", i);
                            const fs::path pl = root / names[s] / "left" / id, pr = root / names[s] / "right" / id, pd = root / names[s] / "depth" / id;
                            if (!(fs::exists(pl) && fs::exists(pr) && fs::exists(pd))) {
                                if (!world) {
                                    Rng rng = Rng(cfg.seed).split(std::uint64_t(s)).split(sc);
                                    world = make_world(cfg, rng);
                                }
                                const auto [cl, cr] = rig.cameras(poses[s][i].body_rotation, poses[s][i].body_position);
                                render::draw(world->scene, cl, left, {.supersample = cfg.supersample});
                                render::draw(world->scene, cr, right, {.supersample = cfg.supersample});
                                depth.pixels.resize(left.depth.size());
                                for (std::size_t p = 0; p < left.depth.size(); ++p) {
                                    const float mm = left.depth[p] * 1000.f;  // 0 = none: sky, or beyond 65.535 m
                                    depth.pixels[p] = std::isfinite(mm) && mm < 65535.5f ? std::uint16_t(std::lround(mm)) : 0;
                                }
                                img.pixels = left.rgb;
                                io::write_png(pl, img);
                                img.pixels = right.rgb;
                                io::write_png(pr, img);
                                io::write_png16(pd, depth);
                                ++made;
                            }
                            ++done;
                        }
                    }
                });
            }
          } catch (...) {
            failure = std::current_exception();
            done = total;
          }
        });
        Progress bar(stderr, total, {.quiet = args.quiet, .unit = "pairs"});
        for (std::size_t d = 0; d < total;) {
            std::this_thread::sleep_for(std::chrono::milliseconds(250));
            d = done.load();
            if (bar.due()) bar.show(d, std::string(folder) + ": " + std::to_string(made.load()) + " rendered now");
        }
        worker.join();
        bar.interrupt();
        if (failure) std::rethrow_exception(failure);  // e.g. a full disk: what is written stays valid
        std::printf("%s: %zu train + %zu test pairs (%zu rendered now, %zu kept)\n", root.c_str(), cfg.train, cfg.test, made.load(),
                    total - made.load());
    }
    return 0;
}
