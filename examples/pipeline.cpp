// examples/pipeline.cpp: the main job (README quick start, `bash scripts/main.sh`).
//
// For now it is the foundation's end-to-end check: a small conv net learns, from images it
// generates itself, where a coloured disc sits and how large it is (regression of centre and
// radius). It prints the training loss falling and the held-out error, and writes
// results/pipeline/{report.json, report.md, samples.png}. The navigation issue turns this program
// into the whole thesis pipeline (render, PPO with the view-synthesis auxiliary task, evaluation).
//   pipeline                          embedded default configuration
//   pipeline --steps=2000 --lr=1e-3   overrides;  pipeline --config my.json
#include "parallax/io/atomic_file.hpp"
#include "parallax/io/json_config.hpp"
#include "parallax/io/png.hpp"
#include "parallax/layers/conv2d.hpp"
#include "parallax/layers/flatten.hpp"
#include "parallax/layers/linear.hpp"
#include "parallax/layers/max_pool2d.hpp"
#include "parallax/layers/relu.hpp"
#include "parallax/nets/sequential.hpp"
#include "parallax/optim/adamw.hpp"
#include "parallax/optim/losses.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

using namespace parallax;

struct PipelineConfig {
    std::uint64_t seed = 1;
    std::size_t steps = 1500;
    std::size_t batch = 32;
    double lr = 2e-3;
    double weight_decay = 1e-4;
    std::size_t threads = 0;  // 0: PARALLAX_NUM_THREADS or every core
    std::size_t log_every = 100;
    std::size_t test_images = 256;
    std::string out = "results/pipeline";

    template <class V>
    void fields(V& v)
    {
        v("seed", seed);
        v("steps", steps);
        v("batch", batch);
        v("lr", lr);
        v("weight_decay", weight_decay);
        v("threads", threads);
        v("log_every", log_every);
        v("test_images", test_images);
        v("out", out);
    }
};

constexpr const char* embedded_config = R"({ "seed": 1, "steps": 1500, "batch": 32, "lr": 0.002 })";

constexpr std::size_t side = 32;
using Image = Shape<side, side, 3>;
using Target = Shape<3>;  // centre x, centre y, radius; in units of the image side
using Net = Sequential<Image, Conv2d<16, 3, 1, 1>, ReLU, MaxPool2d<2>, Conv2d<32, 3, 1, 1>, ReLU, MaxPool2d<2>,
                       Conv2d<32, 3, 1, 1>, ReLU, MaxPool2d<2>, Flatten, Linear<64>, ReLU, Linear<3>>;

// One disc on noise; sample i of a batch draws from its own split, so the data is a function of the seed.
void make_batch(Rng rng, Tensor<Image>& x, Tensor<Target>& y)
{
    for (std::size_t b = 0; b < x.batch(); ++b) {
        Rng r = rng.split(b);
        const float cx = r.uniform(6, side - 6), cy = r.uniform(6, side - 6), rad = r.uniform(2.5f, 6.f);
        const float col[3] = {r.uniform(0.4f, 1.f), r.uniform(0.4f, 1.f), r.uniform(0.4f, 1.f)};
        for (std::size_t i = 0; i < side; ++i)
            for (std::size_t j = 0; j < side; ++j) {
                const float d = std::hypot(float(j) + 0.5f - cx, float(i) + 0.5f - cy);
                const float inside = std::clamp(rad - d + 0.5f, 0.f, 1.f);  // anti-aliased edge
                for (std::size_t c = 0; c < 3; ++c) x(b, i, j, c) = inside * col[c] + (1 - inside) * r.uniform(0.f, 0.3f);
            }
        y(b, 0) = cx / side;
        y(b, 1) = cy / side;
        y(b, 2) = rad / side;
    }
}

int main(int argc, char** argv)
try {
    auto cfg = io::config_from_string<PipelineConfig>(embedded_config);
    io::apply_command_line(cfg, argc, argv);
    ThreadPool pool(cfg.threads ? cfg.threads : default_thread_count());
    std::printf("parallax pipeline (foundation scale): disc localisation with a 3-conv net, %zu steps of batch %zu, %zu threads, seed %llu\n",
                cfg.steps, cfg.batch, pool.size(), static_cast<unsigned long long>(cfg.seed));

    Rng root(cfg.seed);
    Net net;
    Rng init = root.split(0);
    net.init(init);
    optim::AdamW opt(net, {.lr = cfg.lr, .weight_decay = cfg.weight_decay}, optim::weight_decay_groups(), &pool);

    Tensor<Image> x(cfg.batch), dx, test_x(cfg.test_images);
    Tensor<Target> y(cfg.batch), pred, dpred, test_y(cfg.test_images), test_pred;
    Net::Cache cache, test_cache;
    make_batch(root.split(1), test_x, test_y);

    auto evaluate = [&] {
        Context ctx{Mode::eval, &pool};
        net.forward(test_x, test_pred, test_cache, ctx);
        double centre_err = 0;
        for (std::size_t b = 0; b < test_x.batch(); ++b)
            centre_err += std::hypot(test_pred(b, 0) - test_y(b, 0), test_pred(b, 1) - test_y(b, 1)) * side;
        return std::pair{optim::mse_loss(test_pred, test_y), centre_err / double(test_x.batch())};
    };

    nlohmann::ordered_json log = nlohmann::ordered_json::array();
    const auto [mse0, err0] = evaluate();
    std::printf("step %5d  test mse %.5f  centre error %.2f px (untrained)\n", 0, mse0, err0);
    double first_loss = -1, last_loss = 0, window = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t step = 1; step <= cfg.steps; ++step) {
        make_batch(root.split(2).split(step), x, y);
        Context ctx{Mode::train, &pool, root.split(3).split(step)};
        net.forward(x, pred, cache, ctx);
        const double loss = optim::mse_loss(pred, y, &dpred);
        net.backward(x, pred, dpred, dx, cache, ctx);
        opt.step();
        opt.zero_grad();
        window += loss;
        if (first_loss < 0) first_loss = loss;
        if (step % cfg.log_every == 0 || step == cfg.steps) {
            const std::size_t n = step % cfg.log_every == 0 ? cfg.log_every : step % cfg.log_every;
            last_loss = window / double(n);
            window = 0;
            const auto [mse, err] = evaluate();
            const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            std::printf("step %5zu  train mse %.5f  test mse %.5f  centre error %.2f px  %.0f images/s\n", step, last_loss, mse,
                        err, double(step * cfg.batch) / secs);
            std::fflush(stdout);
            log.push_back({{"step", step}, {"train_mse", last_loss}, {"test_mse", mse}, {"centre_error_px", err}});
        }
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto [mse, err] = evaluate();

    // Report: JSON, markdown, and a PNG of test images with the predicted centre marked.
    std::filesystem::create_directories(cfg.out);
    nlohmann::ordered_json report = {
        {"program", "pipeline"},
        {"scale", "foundation check: disc localisation, 32x32 images, " + std::to_string(cfg.steps) + " steps"},
        {"config", io::to_json(cfg)},
        {"threads", pool.size()},
        {"seconds", secs},
        {"first_train_mse", first_loss},
        {"final_test_mse", mse},
        {"untrained_test_mse", mse0},
        {"final_centre_error_px", err},
        {"log", log}};
    io::write_file_atomic(std::filesystem::path(cfg.out) / "report.json", report.dump(2) + "\n");
    char md[1024];
    std::snprintf(md, sizeof md,
                  "# parallax pipeline report\n\nScale: foundation check (disc localisation on generated 32x32 images, %zu steps of batch %zu, %zu threads, %.1f s). "
                  "The thesis has no counterpart for this stage; the full pipeline replaces it.\n\n"
                  "| metric | untrained | trained |\n|---|---|---|\n| test MSE | %.5f | %.5f |\n| centre error (px) | %.2f | %.2f |\n",
                  cfg.steps, cfg.batch, pool.size(), secs, mse0, mse, err0, err);
    io::write_file_atomic(std::filesystem::path(cfg.out) / "report.md", std::string(md));
    io::Image8 strip{side * 8, side, 3, std::vector<std::uint8_t>(side * 8 * side * 3)};
    for (std::size_t k = 0; k < 8 && k < test_x.batch(); ++k)
        for (std::size_t i = 0; i < side; ++i)
            for (std::size_t j = 0; j < side; ++j) {
                const bool mark = std::abs(float(j) + 0.5f - test_pred(k, 0) * side) < 0.7f || std::abs(float(i) + 0.5f - test_pred(k, 1) * side) < 0.7f;
                for (std::size_t c = 0; c < 3; ++c) {
                    const float v = mark ? (c == 0 ? 1.f : 0.f) : test_x(k, i, j, c);
                    strip.pixels[(i * side * 8 + k * side + j) * 3 + c] = std::uint8_t(std::clamp(v, 0.f, 1.f) * 255.f + 0.5f);
                }
            }
    io::write_png(std::filesystem::path(cfg.out) / "samples.png", strip);
    std::printf("train mse %.5f -> %.5f; test mse %.5f -> %.5f; centre error %.2f -> %.2f px; %.1f s\nwrote %s/{report.json, report.md, samples.png}\n",
                first_loss, last_loss, mse0, mse, err0, err, secs, cfg.out.c_str());
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "pipeline: %s\n", e.what());
    return 1;
}
