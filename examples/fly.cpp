// examples/fly.cpp: a scripted drone flies through a generated scene, for a person to look at.
//
// A privileged planner (A* on a 0.2 m grid of the map at flight altitude, obstacles grown by the
// body radius and a margin) gives waypoints; a waypoint follower turns them into the environment's
// actions (heading-frame velocity toward the next waypoint, yaw rate toward the direction of
// travel). Writes <out>/top_view.png (walls, obstacles, the flown path, start, goal and the success
// region) and <out>/onboard.png (left frames over right frames, one column every `frame_every` steps).
//   fly                                    # indoor training map, seed 1, into ./fly_out
//   fly --outdoor --seed=4 --out=/tmp/fly  # outdoor map
#include "parallax/io/json_config.hpp"
#include "parallax/io/png.hpp"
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

struct Canvas {
    io::Image8 img;
    double x0, y1, scale;  // world x0 at the left edge, y1 at the top (y left = up in the picture)
    Canvas(const render::Bounds& b, double s)
        : x0(std::max<double>(b.x_min, -8.0) - 1.0), y1(b.y_max + 1.0), scale(s)
    {
        const double x1 = std::min<double>(b.x_max, 45.0) + 1.0, y0 = b.y_min - 1.0;
        img.width = std::size_t((x1 - x0) * s);
        img.height = std::size_t((y1 - y0) * s);
        img.channels = 3;
        img.pixels.assign(img.width * img.height * 3, 235);
    }
    void put(int px, int py, std::array<std::uint8_t, 3> c)
    {
        if (px < 0 || py < 0 || px >= int(img.width) || py >= int(img.height)) return;
        for (int k = 0; k < 3; ++k) img.at(std::size_t(py), std::size_t(px), std::size_t(k)) = c[std::size_t(k)];
    }
    std::pair<double, double> to_px(double x, double y) const { return {(x - x0) * scale, (y1 - y) * scale}; }
    void disc(double x, double y, double r, std::array<std::uint8_t, 3> c, bool ring = false)
    {
        const auto [cx, cy] = to_px(x, y);
        const double rp = r * scale;
        for (int py = int(cy - rp) - 1; py <= int(cy + rp) + 1; ++py)
            for (int px = int(cx - rp) - 1; px <= int(cx + rp) + 1; ++px) {
                const double d = std::hypot(px - cx, py - cy);
                if (ring ? std::abs(d - rp) < 0.8 : d <= rp) put(px, py, c);
            }
    }
    void line(double xa, double ya, double xb, double yb, std::array<std::uint8_t, 3> c)
    {
        const auto [ax, ay] = to_px(xa, ya);
        const auto [bx, by] = to_px(xb, yb);
        const int n = int(std::max(std::abs(bx - ax), std::abs(by - ay))) + 1;
        for (int k = 0; k <= n; ++k) {
            const double t = double(k) / n;
            put(int(ax + t * (bx - ax)), int(ay + t * (by - ay)), c);
            put(int(ax + t * (bx - ax)) + 1, int(ay + t * (by - ay)), c);
        }
    }
};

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
    io::Image8 strip;
    const int s = int(Env::image_size);
    strip.width = std::size_t(s * cfg.max_frames);
    strip.height = std::size_t(2 * s);
    strip.channels = 3;
    strip.pixels.assign(strip.width * strip.height * 3, 0);
    int frames = 0;
    auto grab = [&] {
        if (frames >= cfg.max_frames) return;
        for (int eye = 0; eye < 2; ++eye) {
            const auto& f = eye == 0 ? env.left_frame() : env.right_frame();
            for (int y = 0; y < s; ++y)
                for (int x = 0; x < s; ++x)
                    for (int k = 0; k < 3; ++k)
                        strip.at(std::size_t(eye * s + y), std::size_t(frames * s + x), std::size_t(k)) = f.pixel(x, y)[k];
        }
        ++frames;
    };
    grab();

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
        if (r->info.steps % std::size_t(cfg.frame_every) == 0) grab();
    }
    std::printf("%s after %zu steps (%.1f s): %s, progress %.3f, return %.2f, distance to goal %.2f m\n",
                r->info.success ? "success" : r->info.collision ? "crash" : "time out", r->info.steps, r->info.time,
                r->info.collision ? std::string(to_string(r->info.contact)).c_str() : "no contact", r->info.progress, total,
                r->info.distance_to_goal);

    Canvas top(e.world.bounds, 12.0);
    if (e.world.bounds.walls) {
        const auto& b = e.world.bounds;
        top.line(b.x_min, b.y_min, b.x_max, b.y_min, {40, 40, 40});
        top.line(b.x_min, b.y_max, b.x_max, b.y_max, {40, 40, 40});
        top.line(b.x_min, b.y_min, b.x_min, b.y_max, {40, 40, 40});
        top.line(b.x_max, b.y_min, b.x_max, b.y_max, {40, 40, 40});
    } else {
        top.line(-8, e.world.bounds.y_min, 45, e.world.bounds.y_min, {150, 110, 60});
        top.line(-8, e.world.bounds.y_max, 45, e.world.bounds.y_max, {150, 110, 60});
    }
    for (const auto& o : e.world.obstacles)
        top.disc(o.centre.x(), o.centre.y(), o.radius,
                 o.kind == render::Obstacle::Kind::sphere ? std::array<std::uint8_t, 3>{60, 150, 60} : std::array<std::uint8_t, 3>{200, 40, 30});
    top.line(params.success_x, e.goal.y() - params.success_radius, params.success_x, e.goal.y() + params.success_radius, {230, 180, 0});
    top.disc(e.goal.x(), e.goal.y(), params.success_radius, {230, 180, 0}, true);
    for (std::size_t k = 1; k < waypoints.size(); ++k)
        top.line(waypoints[k - 1].x(), waypoints[k - 1].y(), waypoints[k].x(), waypoints[k].y(), {170, 170, 220});
    for (std::size_t k = 1; k < flown.size(); ++k) top.line(flown[k - 1].x(), flown[k - 1].y(), flown[k].x(), flown[k].y(), {20, 60, 220});
    top.disc(e.start.x(), e.start.y(), 0.5, {0, 170, 0});
    top.disc(e.goal.x(), e.goal.y(), 0.5, {230, 140, 0});
    if (r->info.collision) top.disc(flown.back().x(), flown.back().y(), 0.6, {0, 0, 0}, true);

    strip.width = std::size_t(s * frames);
    io::Image8 trimmed = strip;
    trimmed.pixels.resize(trimmed.width * trimmed.height * 3);
    for (std::size_t y = 0; y < strip.height; ++y)
        for (std::size_t x = 0; x < trimmed.width; ++x)
            for (std::size_t k = 0; k < 3; ++k) trimmed.at(y, x, k) = strip.pixels[(y * std::size_t(s * cfg.max_frames) + x) * 3 + k];

    std::filesystem::create_directories(cfg.out);
    io::write_png(std::filesystem::path(cfg.out) / "top_view.png", top.img);
    io::write_png(std::filesystem::path(cfg.out) / "onboard.png", trimmed);
    std::printf("wrote %s/top_view.png (%zux%zu) and %s/onboard.png (%d columns: left above right)\n", cfg.out.c_str(),
                top.img.width, top.img.height, cfg.out.c_str(), frames);
    return 0;
}

int main(int argc, char** argv)
{
    try {
        FlyConfig cfg;
        const auto cl = io::apply_command_line(cfg, argc, argv);
        if (cl.help) {
            std::printf("%s\n", io::to_json(cfg).dump(2).c_str());
            return 0;
        }
        return cfg.outdoor ? fly<OutdoorNavEnv>(cfg) : fly<IndoorNavEnv>(cfg);
    } catch (const std::exception& ex) {
        std::fprintf(stderr, "fly: %s\n", ex.what());
        return 1;
    }
}
