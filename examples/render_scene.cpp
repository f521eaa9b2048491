// examples/render_scene.cpp: look at a generated world. Writes, under --out:
//   left.png, right.png   the stereo pair seen from the spawn line (thesis rig: 0.48 m, 91 deg)
//   depth.png             the left view's depth, colour-mapped (near = warm, far = cool, sky = black)
//   top.png               a top view: floor, walls, obstacles, spawn line (green), goal line (blue),
//                         the drone (white) and its field of view
//   views.png, views.svg  left | right | depth side by side, captioned
//   render_scene --scene=outdoor --seed=3 --size=224 --out=/tmp/scene
#include "cli.hpp"

#include "parallax/core/random.hpp"
#include "parallax/io/image_grid.hpp"
#include "parallax/io/json_config.hpp"
#include "parallax/io/png.hpp"
#include "parallax/render/rasterizer.hpp"
#include "parallax/render/scenes.hpp"
#include "parallax/render/stereo.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

using namespace parallax;

struct SceneConfig {
    std::string scene = "indoor";  // or "outdoor"
    std::uint64_t seed = 1;
    bool evaluation = false;       // evaluation Poisson radius (3 / 5 m) instead of a training draw
    int size = 224;
    double baseline = 0.48;
    double y = 0.0, z = 3.0, yaw_degrees = 0.0;  // the drone on the spawn line x = -1.8
    std::string out = "results/render_scene";
    template <class V>
    void fields(V& v)
    {
        v("scene", scene), v("seed", seed), v("evaluation", evaluation), v("size", size), v("baseline", baseline);
        v("y", y), v("z", z), v("yaw_degrees", yaw_degrees), v("out", out);
    }
    // Checked right after parsing, before anything is written.
    void validate() const
    {
        io::check_config(scene == "indoor" || scene == "outdoor", "scene", "must be indoor or outdoor");
        io::check_config(size > 0 && size <= 4096, "size", "must be in 1..4096 pixels");
        io::check_config(std::isfinite(baseline) && baseline > 0, "baseline", "must be a positive number of metres");
        io::check_config(!out.empty(), "out", "must name a folder");
    }
};

// A perceptual-ish ramp from warm (near) to cool (far) on log depth, 0.5 m .. 60 m.
std::array<std::uint8_t, 3> depth_colour(float z)
{
    if (!std::isfinite(z)) return {0, 0, 0};
    const float t = std::clamp(std::log(z / 0.5f) / std::log(120.f), 0.f, 1.f);
    const float r = std::clamp(1.5f - std::abs(4.f * t - 1.f), 0.f, 1.f), g = std::clamp(1.5f - std::abs(4.f * t - 2.f), 0.f, 1.f),
                b = std::clamp(1.5f - std::abs(4.f * t - 3.f), 0.f, 1.f);
    return {std::uint8_t(255 * r), std::uint8_t(255 * g), std::uint8_t(255 * b)};
}

int main(int argc, char** argv)
{
    SceneConfig cfg;
    cli::parse(cfg, argc, argv,
               {"render_scene",
                "renders a generated world (indoor warehouse or outdoor forest) from the spawn line with the thesis's\n"
                "stereo rig; writes <out>/left.png, right.png, depth.png (colour-mapped), top.png (a top view) and\n"
                "views.png / views.svg (the three side by side, captioned).",
                "render_scene --scene=outdoor --seed=3 --size=224 --out=/tmp/scene"});
    Rng rng(cfg.seed);
    const bool indoor = cfg.scene == "indoor";
    const render::World world = indoor ? render::make_indoor(cfg.evaluation ? render::IndoorParams::evaluation() : render::IndoorParams::training(rng), rng)
                                       : render::make_outdoor(cfg.evaluation ? render::OutdoorParams::evaluation() : render::OutdoorParams::training(rng), rng);
    const auto rig = render::StereoRig::asymmetric(render::Intrinsics::from_hfov(cfg.size, cfg.size, 91.f), float(cfg.baseline));
    const float yaw = float(cfg.yaw_degrees) * 3.14159265f / 180.f;
    const Eigen::Quaternionf q(Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()));
    const Eigen::Vector3f body(-1.8f, float(cfg.y), float(cfg.z));
    const auto [lc, rc] = rig.cameras(q, body);
    render::RenderTarget left, right;
    render::draw(world.scene, lc, left, {.supersample = true});
    render::draw(world.scene, rc, right, {.supersample = true});

    const std::filesystem::path out(cfg.out);
    std::filesystem::create_directories(out);
    const auto n = std::size_t(cfg.size);
    io::write_png(out / "left.png", io::Image8{n, n, 3, left.rgb});
    io::write_png(out / "right.png", io::Image8{n, n, 3, right.rgb});
    io::Image8 depth{n, n, 3, std::vector<std::uint8_t>(n * n * 3)};
    for (std::size_t i = 0; i < n * n; ++i) {
        const auto c = depth_colour(left.depth[i]);
        std::copy(c.begin(), c.end(), depth.pixels.begin() + std::ptrdiff_t(3 * i));
    }
    io::write_png(out / "depth.png", depth);
    char title[160];
    std::snprintf(title, sizeof title, "%s world, seed %llu, baseline %.2f m", cfg.scene.c_str(), (unsigned long long)cfg.seed, cfg.baseline);
    io::ImageGrid views{.title = title, .columns = 3, .scale = std::max<std::size_t>(1, 256 / n)};
    views.add(io::Image8{n, n, 3, left.rgb}, "left camera").add(io::Image8{n, n, 3, right.rgb}, "right camera");
    views.add(depth, "left depth (warm: near, cool: far, black: sky)");
    views.write_png(out / "views.png"), views.write_svg(out / "views.svg");

    // Top view, 10 px per metre, x (forward) up the image, y (left) to the left.
    const float x0 = -8.f, x1 = 42.f, y0 = -14.f, y1 = 14.f, ppm = 10.f;
    const auto tw = std::size_t((y1 - y0) * ppm), th = std::size_t((x1 - x0) * ppm);
    io::Image8 top{tw, th, 3, std::vector<std::uint8_t>(tw * th * 3, 0)};
    auto world_at = [&](std::size_t col, std::size_t row) {
        return Eigen::Vector2f(x1 - (float(row) + 0.5f) / ppm, y1 - (float(col) + 0.5f) / ppm);
    };
    const render::Bounds& b = world.bounds;
    for (std::size_t row = 0; row < th; ++row)
        for (std::size_t col = 0; col < tw; ++col) {
            const Eigen::Vector2f p = world_at(col, row);
            std::array<std::uint8_t, 3> c = indoor ? std::array<std::uint8_t, 3>{90, 88, 84} : std::array<std::uint8_t, 3>{70, 95, 45};
            const bool inside = p.x() >= b.x_min && p.x() <= b.x_max && p.y() >= b.y_min && p.y() <= b.y_max;
            if (!inside) c = b.walls ? std::array<std::uint8_t, 3>{30, 30, 34} : std::array<std::uint8_t, 3>{50, 70, 35};
            if (!b.walls && std::abs(std::abs(p.y()) - b.y_max) < 0.1f) c = {200, 200, 60};  // the |y| limit outdoors
            if (std::abs(p.x() + 1.8f) < 0.1f && std::abs(p.y()) <= 8.f) c = {40, 220, 60};    // spawn line
            if (std::abs(p.x() - 32.f) < 0.1f && std::abs(p.y()) <= 6.f) c = {60, 110, 255};   // goal line
            // Field of view of the left camera, as two rays.
            const Eigen::Vector2f d = p - Eigen::Vector2f(lc.position.x(), lc.position.y());
            const float ang = std::atan2(d.y(), d.x()) - yaw, half = 0.5f * 91.f * 3.14159265f / 180.f;
            if (d.norm() < 25.f && std::abs(std::abs(std::remainder(ang, 6.2831853f)) - half) < 0.004f * 25.f / std::max(d.norm(), 1.f))
                c = {230, 230, 230};
            for (const auto& o : world.obstacles) {
                const float r = o.kind == render::Obstacle::Kind::sphere ? o.radius : o.radius;
                if ((p - Eigen::Vector2f(o.centre.x(), o.centre.y())).norm() <= r)
                    c = o.kind == render::Obstacle::Kind::cylinder && indoor ? std::array<std::uint8_t, 3>{200, 30, 25}
                        : o.kind == render::Obstacle::Kind::cylinder       ? std::array<std::uint8_t, 3>{110, 75, 45}
                                                                             : std::array<std::uint8_t, 3>{30, 120, 30};
            }
            if ((p - Eigen::Vector2f(body.x(), body.y())).norm() < 0.4f) c = {255, 255, 255};
            std::copy(c.begin(), c.end(), top.pixels.begin() + std::ptrdiff_t(3 * (row * tw + col)));
        }
    io::write_png(out / "top.png", top);
    std::printf("%s world, seed %llu: %zu obstacles, %zu triangles; wrote %s/{left,right,depth,top,views}.png and views.svg\n", cfg.scene.c_str(),
                (unsigned long long)cfg.seed, world.obstacles.size(), world.scene.triangles().size(), out.c_str());
    return 0;
}
