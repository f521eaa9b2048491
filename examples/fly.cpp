// examples/fly.cpp: a scripted drone flies through a generated scene, for a person to look at.
//
// A privileged planner (A* on a 0.2 m grid of the map at flight altitude, obstacles grown by the
// body radius and a margin) gives waypoints; a waypoint follower turns them into the environment's
// actions (heading-frame velocity toward the next waypoint, yaw rate toward the direction of
// travel). Writes <out>/top_view.png (walls, obstacles, the flown path, start, goal and the success
// region) and <out>/onboard.png (left frames over right frames, one column every `frame_every` steps),
// each also as .svg.
//   fly                                    # indoor training map, seed 1, into ./fly_out
//   fly --outdoor --seed=4 --out=/tmp/fly  # outdoor map
#include "cli.hpp"

#include "parallax/io/image_grid.hpp"
#include "parallax/io/json_config.hpp"
#include "parallax/io/plot.hpp"
#include "parallax/sim/collision.hpp"
#include "parallax/sim/nav_env.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <queue>
#include <string>
#include <vector>

using namespace parallax;
using namespace parallax::sim;

struct FlyConfig {
    std::uint64_t seed = 1;
    bool outdoor = false;
    bool evaluation = false;      // evaluation map distribution (fixed Poisson radius)
    std::string out = "fly_out";
    double cruise_speed = 2.0;    // m/s
    double margin = 0.45;         // m of clearance the planner keeps beyond the body radius
    int frame_every = 10;         // policy steps between onboard frames in the strip
    int max_frames = 24;

    template <class V>
    void fields(V& v)
    {
        v("seed", seed);
        v("outdoor", outdoor);
        v("evaluation", evaluation);
        v("out", out);
        v("cruise_speed", cruise_speed);
        v("margin", margin);
        v("frame_every", frame_every);
        v("max_frames", max_frames);
    }
    // Checked right after parsing, before anything is written (frame_every = 0 was a division by zero).
    void validate() const
    {
        io::check_config(!out.empty(), "out", "must name a folder");
        io::check_config(std::isfinite(cruise_speed) && cruise_speed > 0, "cruise_speed", "must be a positive speed");
        io::check_config(std::isfinite(margin) && margin >= 0, "margin", "must be >= 0");
        io::check_config(frame_every > 0 && max_frames > 0, "frame_every", "and max_frames must be > 0");
    }
};

namespace {

// A* over a grid of free cells at altitude z; returns world waypoints from start to goal.
std::vector<Eigen::Vector2d> plan(const render::World& w, const Eigen::Vector3d& start, const Eigen::Vector3d& goal,
                                  double clearance)
{
    const double cell = 0.2;
    const double x0 = std::max<double>(w.bounds.x_min, -8.0), x1 = std::min<double>(w.bounds.x_max, 45.0);
    const double y0 = w.bounds.y_min, y1 = w.bounds.y_max;
    const int nx = int((x1 - x0) / cell) + 1, ny = int((y1 - y0) / cell) + 1;
    std::vector<char> blocked(std::size_t(nx) * std::size_t(ny), 0);
    auto at = [&](int i, int j) { return std::size_t(j) * std::size_t(nx) + std::size_t(i); };
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const Eigen::Vector3d p(x0 + i * cell, y0 + j * cell, start.z());
            bool b = p.y() - clearance < y0 || p.y() + clearance > y1 || p.x() - clearance < x0 || p.x() + clearance > x1;
            for (const auto& o : w.obstacles)
                if (!b && distance_squared(o, p) < clearance * clearance) b = true;
            blocked[at(i, j)] = b;
        }
    auto to_cell = [&](const Eigen::Vector3d& p) {
        return std::pair<int, int>{std::clamp(int(std::lround((p.x() - x0) / cell)), 0, nx - 1),
                                   std::clamp(int(std::lround((p.y() - y0) / cell)), 0, ny - 1)};
    };
    const std::pair<int, int> sc = to_cell(start), gc = to_cell(goal);
    const int si = sc.first, sj = sc.second, gi = gc.first, gj = gc.second;  // plain ints: lambdas capture them
    std::vector<double> cost(blocked.size(), 1e30);
    std::vector<int> parent(blocked.size(), -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
    auto h = [&](int i, int j) { return std::hypot(double(i - gi), double(j - gj)); };
    cost[at(si, sj)] = 0;
    open.push({h(si, sj), int(at(si, sj))});
    while (!open.empty()) {
        const auto [f, idx] = open.top();
        open.pop();
        const int i = idx % nx, j = idx / nx;
        if (i == gi && j == gj) break;
        if (f - h(i, j) > cost[std::size_t(idx)] + 1e-9) continue;
        for (int dj = -1; dj <= 1; ++dj)
            for (int di = -1; di <= 1; ++di) {
                const int a = i + di, b = j + dj;
                if ((di == 0 && dj == 0) || a < 0 || b < 0 || a >= nx || b >= ny || blocked[at(a, b)]) continue;
                const double c = cost[std::size_t(idx)] + std::hypot(double(di), double(dj));
                if (c < cost[at(a, b)]) {
                    cost[at(a, b)] = c;
                    parent[at(a, b)] = idx;
                    open.push({c + h(a, b), int(at(a, b))});
                }
            }
    }
    std::vector<Eigen::Vector2d> path;
    for (int idx = int(at(gi, gj)); idx >= 0; idx = parent[std::size_t(idx)]) {
        path.emplace_back(x0 + (idx % nx) * cell, y0 + (idx / nx) * cell);
        if (idx == int(at(si, sj))) break;
    }
    std::reverse(path.begin(), path.end());
    if (path.size() < 2 || (path.front() - start.head<2>()).norm() > 1.0) return {goal.head<2>()};  // no path: straight
    // Keep every 5th cell (1 m): the follower smooths the rest.
    std::vector<Eigen::Vector2d> waypoints;
    for (std::size_t k = 5; k < path.size(); k += 5) waypoints.push_back(path[k]);
    waypoints.push_back(goal.head<2>());
    return waypoints;
}

}  // namespace

template <class Env>
int fly(const FlyConfig& cfg)
{
    NavEnvParams params = Env::terrain == Terrain::indoor ? NavEnvParams::indoor() : NavEnvParams::outdoor();
    params.evaluation = cfg.evaluation;
    Env env(params);
    env.reset(cfg.seed);
    const Episode& e = env.episode();
    const auto waypoints = plan(e.world, e.start, e.goal, params.drone_radius + cfg.margin);
    std::printf("%s map, seed %llu: %zu obstacles, start (%.1f, %.1f, %.1f), goal (%.1f, %.1f, %.1f), %zu waypoints\n",
                Env::terrain == Terrain::indoor ? "indoor" : "outdoor", (unsigned long long)cfg.seed, e.world.obstacles.size(),
                e.start.x(), e.start.y(), e.start.z(), e.goal.x(), e.goal.y(), e.goal.z(), waypoints.size());

    std::vector<Eigen::Vector3d> flown{env.state().position};
    const std::size_t s = Env::image_size;
    std::vector<io::Image8> lefts, rights;  // one onboard frame every frame_every steps
    std::vector<std::size_t> frame_steps;
    auto grab = [&](std::size_t step) {
        if (int(lefts.size()) >= cfg.max_frames) return;
        for (int eye = 0; eye < 2; ++eye) {
            const auto& f = eye == 0 ? env.left_frame() : env.right_frame();
            io::Image8 img{s, s, 3, std::vector<std::uint8_t>(s * s * 3)};
            for (std::size_t y = 0; y < s; ++y)
                for (std::size_t x = 0; x < s; ++x)
                    for (std::size_t k = 0; k < 3; ++k) img.at(y, x, k) = f.pixel(int(x), int(y))[k];
            (eye == 0 ? lefts : rights).push_back(std::move(img));
        }
        frame_steps.push_back(step);
    };
    grab(0);

    std::size_t next = 0;
    double total = 0;
    const typename Env::StepResult* r = nullptr;
    while (!env.done()) {
        const MultirotorState& st = env.state();
        while (next + 1 < waypoints.size() && (waypoints[next] - st.position.head<2>()).norm() < 1.2) ++next;
        const Eigen::Vector2d to = waypoints[next] - st.position.head<2>();
        const double yaw = yaw_of(st.attitude);
        const double c = std::cos(yaw), sn = std::sin(yaw);
        const Eigen::Vector2d v = to.normalized() * std::min(cfg.cruise_speed, 0.8 * to.norm() + 0.3);
        const double heading_error = std::remainder(std::atan2(to.y(), to.x()) - yaw, 2 * std::numbers::pi);
        const typename Env::Action a{float(c * v.x() + sn * v.y()), float(-sn * v.x() + c * v.y()),
                                     float(1.5 * (e.goal.z() - st.position.z())), float(1.5 * heading_error)};
        r = &env.step(a);
        total += r->reward;
        flown.push_back(env.state().position);
        if (r->info.steps % std::size_t(cfg.frame_every) == 0) grab(r->info.steps);
    }
    std::printf("%s after %zu steps (%.1f s): %s, progress %.3f, return %.2f, distance to goal %.2f m\n",
                r->info.success ? "success" : r->info.collision ? "crash" : "time out", r->info.steps, r->info.time,
                r->info.collision ? std::string(to_string(r->info.contact)).c_str() : "no contact", r->info.progress, total,
                r->info.distance_to_goal);

    const auto& b = e.world.bounds;
    io::Plot top{.title = std::string(Env::terrain == Terrain::indoor ? "Indoor" : "Outdoor") + " map, seed " + std::to_string(cfg.seed) +
                          ": scripted flight (" + (r->info.success ? "success" : r->info.collision ? "crash" : "time out") + ")",
                 .x_label = "x (m)", .y_label = "y (m)", .x_min = std::max<double>(b.x_min, -8.0) - 1, .x_max = std::min<double>(b.x_max, 45.0) + 1,
                 .y_min = b.y_min - 3, .y_max = b.y_max + 3};  // room below the wall for the scale bar
    top.equal_aspect = true;
    top.grid = false;
    top.legend = io::LegendPlace::outside;
    top.scale_bar = 5;
    top.scale_bar_label = "5 m";
    const double wx0 = b.walls ? b.x_min : -8, wx1 = b.walls ? b.x_max : 45;
    io::Series walls{.label = b.walls ? "walls" : "|y| limit", .x = {wx0, wx1, NAN, wx0, wx1}, .y = {b.y_min, b.y_min, NAN, b.y_max, b.y_max},
                     .colour = b.walls ? io::Rgb{40, 40, 40} : io::Rgb{150, 110, 60}, .line_width = 3};
    if (b.walls) walls.x.insert(walls.x.end(), {NAN, b.x_min, b.x_min, NAN, b.x_max, b.x_max}), walls.y.insert(walls.y.end(), {NAN, b.y_min, b.y_max, NAN, b.y_min, b.y_max});
    top.add_series(std::move(walls));
    io::Circles cylinders{.label = "obstacles", .colour = io::Rgb{200, 40, 30}}, spheres{.label = "spheres", .colour = io::Rgb{60, 150, 60}};
    for (const auto& o : e.world.obstacles) {
        io::Circles& c = o.kind == render::Obstacle::Kind::sphere ? spheres : cylinders;
        c.x.push_back(o.centre.x()), c.y.push_back(o.centre.y()), c.radius.push_back(o.radius);
    }
    if (!cylinders.x.empty()) top.add_circles(std::move(cylinders));
    if (!spheres.x.empty()) top.add_circles(std::move(spheres));
    top.add_circles({.label = "success region", .x = {e.goal.x()}, .y = {e.goal.y()}, .radius = {params.success_radius},
                     .colour = io::Rgb{230, 180, 0}, .alpha = 0.3});
    top.add_series({.label = "success line", .x = {params.success_x, params.success_x},
                    .y = {e.goal.y() - params.success_radius, e.goal.y() + params.success_radius}, .colour = io::Rgb{230, 180, 0}});
    io::Series plan_line{.label = "planned waypoints", .colour = io::Rgb{170, 170, 220}, .line_width = 1.5};
    for (const auto& w : waypoints) plan_line.x.push_back(w.x()), plan_line.y.push_back(w.y());
    top.add_series(std::move(plan_line));
    io::Series path{.label = "flown path", .colour = io::Rgb{20, 60, 220}};
    for (const auto& q : flown) path.x.push_back(q.x()), path.y.push_back(q.y());
    top.add_series(std::move(path));
    top.add_series({.label = "start", .x = {e.start.x()}, .y = {e.start.y()}, .colour = io::Rgb{0, 170, 0}, .line_width = 0, .marker_size = 5});
    top.add_series({.label = "goal", .x = {e.goal.x()}, .y = {e.goal.y()}, .colour = io::Rgb{230, 140, 0}, .line_width = 0, .marker_size = 5});
    if (r->info.collision)
        top.add_series({.label = "crash", .x = {flown.back().x()}, .y = {flown.back().y()}, .colour = io::Rgb{0, 0, 0}, .line_width = 0, .marker_size = 6});

    // Onboard frames: left camera in the top row, right camera below, one column per grabbed step.
    io::ImageGrid onboard{.title = "Onboard stereo frames (top row: left camera, bottom row: right camera)", .columns = lefts.size(), .scale = 2};
    for (std::size_t k = 0; k < lefts.size(); ++k) onboard.add(lefts[k], "step " + std::to_string(frame_steps[k]));
    for (const auto& img : rights) onboard.add(img);

    const std::filesystem::path out(cfg.out);
    std::filesystem::create_directories(out);
    top.write_png(out / "top_view.png", 1400, 700), top.write_svg(out / "top_view.svg", 1050, 525);  // about the map's aspect
    onboard.write_png(out / "onboard.png"), onboard.write_svg(out / "onboard.svg");
    std::printf("wrote %s/top_view.png and %s/onboard.png (%zu columns: left above right), each also .svg\n", cfg.out.c_str(), cfg.out.c_str(),
                lefts.size());
    return 0;
}

int main(int argc, char** argv)
{
    try {
        FlyConfig cfg;
        cli::parse(cfg, argc, argv,
                   {"fly",
                    "a scripted drone (A* waypoints, a waypoint follower) flies through a generated map, for a person to\n"
                    "look at; writes <out>/top_view.png (the map, the plan and the flown path) and <out>/onboard.png (its\n"
                    "stereo frames), each also .svg.",
                    "fly --outdoor --seed=4 --out=/tmp/fly"});
        return cfg.outdoor ? fly<OutdoorNavEnv>(cfg) : fly<IndoorNavEnv>(cfg);
    } catch (const std::exception& ex) {
        std::fprintf(stderr, "fly: %s\n", ex.what());
        return 1;
    }
}
