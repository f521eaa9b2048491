// examples/train_view_synthesis.cpp: trains one of the four view-synthesis nets on a stereo dataset
// folder (SPEC §2; the thesis's Table III), bidirectionally with the direction token.
//
// Net "swin_unet" | "swin_ed" | "cnn_unet" | "cnn_ed", preset "cpu" | "paper", resolution "64x64" |
// "224x224" | "128x384" (the last two when built with -DPARALLAX_VS_ALL_SIZES=1). Writes to `out`: log.jsonl, checkpoint.bin (every N steps; a
// rerun with the same out resumes exactly), samples/epoch_NNN.png (input | target | prediction),
// loss.png and test_psnr.png (each figure also .svg), summary.json and summary.md (the scale it ran
// at, next to the thesis's Table III).
// Under mpirun (built with MPI) the ranks train data-parallel: each takes its share of every batch
// (train.batch is the global batch), gradients are summed in one all-reduce per step, and rank 0
// evaluates and writes everything (vision/view_synthesis_trainer.hpp); every rank reads --data and,
// to resume, --out's checkpoint, so both must be on a file system all ranks see.
//   make_stereo_dataset --size=64 --train=400 --test=80 --out=data/stereo64 --baselines=[0.5]
//   train_view_synthesis --data=data/stereo64/baseline_0.50m --net=swin_unet --train.epochs=5 --train.warmup_epochs=1
//   mpirun -np 2 train_view_synthesis --data=data/stereo64/baseline_0.50m --threads=1
#include "cli.hpp"
#include "progress.hpp"

#include "parallax/io/atomic_file.hpp"
#include "parallax/io/image_grid.hpp"
#include "parallax/io/json_config.hpp"
#include "parallax/io/plot.hpp"
#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/nets/cnn_unet.hpp"
#include "parallax/nets/swin_encoder_decoder.hpp"
#include "parallax/nets/swin_unet.hpp"
#include "parallax/vision/stereo_loader.hpp"
#include "parallax/vision/view_synthesis_trainer.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

using namespace parallax;
namespace fs = std::filesystem;

struct TrainConfig {
    std::string net = "cnn_ed", preset = "cpu", resolution = "64x64";
    std::string data = "data/stereo64/baseline_0.50m", out = "results/view_synthesis";
    std::uint64_t seed = 1;
    std::size_t threads = 0;            // 0: PARALLAX_NUM_THREADS or every core
    std::size_t max_steps = 0;          // stop after this many steps in all (0: the whole schedule)
    std::size_t checkpoint_every = 500;
    std::size_t log_every = 10;
    std::size_t samples = 4;            // test pairs drawn into samples/epoch_NNN.png
    bool resume = true, cache = false;  // cache: decoded pairs in memory (small datasets)
    vision::ViewSynthesisTrainOptions train;
    vision::ViewSynthesisEvalOptions eval;
    template <class V>
    void fields(V& v)
    {
        v("net", net), v("preset", preset), v("resolution", resolution), v("data", data), v("out", out), v("seed", seed);
        v("threads", threads), v("max_steps", max_steps), v("checkpoint_every", checkpoint_every), v("log_every", log_every);
        v("samples", samples), v("resume", resume), v("cache", cache), v("train", train), v("eval", eval);
    }
    // Checked right after parsing, before any file is written: 0 here is a division or an empty loop later.
    void validate() const
    {
        using io::check_config;
        check_config(!data.empty() && !out.empty(), "data", "and out must name folders");
        check_config(checkpoint_every > 0 && log_every > 0, "checkpoint_every", "and log_every must be > 0");
        check_config(train.batch > 0 && train.epochs > 0, "train.batch", "and train.epochs must be > 0");
        check_config(train.warmup_epochs <= train.epochs, "train.warmup_epochs", "must not exceed train.epochs");
        check_config(std::isfinite(train.adamw.lr) && train.adamw.lr > 0, "train.adamw.lr", "must be a positive number");
        check_config(eval.batch > 0, "eval.batch", "must be > 0");
    }
};

constexpr const char* embedded_config = R"({"net": "cnn_ed", "preset": "cpu", "resolution": "64x64",
  "train": {"batch": 8, "epochs": 50, "warmup_epochs": 10, "loss": {"kind": "smooth_l1", "beta": 1.0}}})";

// Thesis Table III (LPIPS, SSIM, PSNR): LDI split 128x384 150 epochs; AvoidBench outdoor 224x224 50 epochs, baseline 0.5 / 1.0 m.
struct TableRow { const char* net; double v[3][3]; };
constexpr TableRow table3[] = {{"swin_unet", {{0.163, 0.790, 20.8}, {0.197, 0.752, 21.2}, {0.260, 0.694, 19.6}}},
                               {"cnn_unet", {{0.176, 0.787, 20.7}, {0.196, 0.754, 21.1}, {0.304, 0.681, 18.4}}},
                               {"swin_ed", {{0.201, 0.781, 21.0}, {0.232, 0.769, 21.5}, {0.311, 0.716, 20.3}}},
                               {"cnn_ed", {{0.438, 0.658, 18.8}, {0.411, 0.624, 19.4}, {0.464, 0.591, 17.3}}}};
constexpr const char* table3_sets[] = {"LDI split, 128x384, 150 epochs", "AvoidBench outdoor 0.5 m, 224x224, 50 epochs",
                                       "AvoidBench outdoor 1.0 m, 224x224, 50 epochs"};

// The JSON-lines log, rewritten atomically; on resume, records past the checkpoint are dropped.
struct Log {
    fs::path path;
    std::vector<std::string> lines;
    void load(std::uint64_t upto)
    {
        std::ifstream in(path);
        for (std::string s; std::getline(in, s);) {
            try {  // a damaged line (a kill mid-write, or nested past the bound) is dropped like a later one
                const auto j = io::parse_json(s, path.string());
                if (j.is_object() && j.contains("step") && j["step"].is_number_unsigned() && j["step"].get<std::uint64_t>() <= upto) lines.push_back(s);
            } catch (const io::Error&) {
            }
        }
    }
    void add(const io::Json& j)
    {
        lines.push_back(j.dump());
        std::string text;
        for (const auto& l : lines) text += l + "\n";
        io::write_file_atomic(path, text);
    }
};

// Training loss and test PSNR against steps, from the log (rewritten after every evaluation).
void plot_curves(const Log& log, const fs::path& out, const std::string& title)
{
    io::Series loss{.label = "training loss (mean over log_every steps)"}, psnr{.label = "test PSNR", .marker_size = 3};
    for (const auto& l : log.lines) {
        const auto j = io::parse_json(l, "log.jsonl");  // Log::load kept only lines that parse
        if (!j.contains("step")) continue;
        if (j.contains("loss") && j["loss"].is_number()) loss.x.push_back(j["step"].get<double>()), loss.y.push_back(j["loss"].get<double>());
        if (j.contains("test_psnr") && j["test_psnr"].is_number()) psnr.x.push_back(j["step"].get<double>()), psnr.y.push_back(j["test_psnr"].get<double>());
    }
    io::Plot lp{.title = "Training loss: " + title, .x_label = "training steps", .y_label = "loss"};
    lp.add_series(std::move(loss));
    lp.write_png(out / "loss.png"), lp.write_svg(out / "loss.svg");
    io::Plot pp{.title = "Test PSNR: " + title, .x_label = "training steps", .y_label = "PSNR (dB)"};
    pp.add_series(std::move(psnr));
    pp.write_png(out / "test_psnr.png"), pp.write_svg(out / "test_psnr.svg");
}

template <class Net>
int run(const TrainConfig& cfg, bool quiet, const DataParallel& group)
{
    constexpr std::size_t H = Net::in_shape::dim(0), W = Net::in_shape::dim(1);
    ThreadPool pool(cfg.threads ? cfg.threads : default_thread_count());
    const vision::StereoFolder folder(cfg.data);
    const vision::StereoLoader<H, W> train(folder, "train", cfg.cache, &pool), test(folder, "test", cfg.cache, &pool);
    auto net = std::make_unique<Net>();
    Rng init = Rng(cfg.seed).split(100);
    net->init(init);
    vision::ViewSynthesisTrainer trainer(*net, cfg.train, train.size(), cfg.seed, &pool);
    PARALLAX_ASSERT(std::size_t(group.size) <= cfg.train.batch, "train_view_synthesis: more MPI ranks than pairs in a batch (train.batch)");
    trainer.distribute(group);
    const bool writer = group.root();  // rank 0 evaluates and writes; the other ranks only train
    const fs::path ckpt = fs::path(cfg.out) / "checkpoint.bin";
    Log log{fs::path(cfg.out) / "log.jsonl", {}};
    if (cfg.resume && fs::exists(ckpt)) {
        trainer.load(ckpt);
        if (writer) std::printf("resumed from %s at step %llu\n", ckpt.c_str(), (unsigned long long)trainer.step());
    }
    if (writer) {
        log.load(trainer.step());
        // Only now, with the resume check passed, does the run write into out.
        fs::create_directories(fs::path(cfg.out) / "samples");
        io::save_config(cfg, fs::path(cfg.out) / "config.json");
    }
    const std::uint64_t limit = cfg.max_steps ? std::min<std::uint64_t>(cfg.max_steps, trainer.total_steps()) : trainer.total_steps();
    if (writer)
        std::printf("%s/%s at %zux%zu: %zu parameters, %zu train / %zu test pairs (%s), %zu steps per epoch, %llu steps, %zu threads x %d ranks\n",
                    cfg.net.c_str(), cfg.preset.c_str(), H, W, parameter_count(*net), train.size(), test.size(), cfg.data.c_str(),
                    trainer.steps_per_epoch(), (unsigned long long)limit, pool.size(), group.size);

    vision::ViewSynthesisMetrics metrics;
    Progress bar(stderr, limit, {.quiet = quiet || !writer}, trainer.step());
    const std::string title = cfg.net + " (" + cfg.preset + ", " + cfg.resolution + ")";
    auto evaluate = [&](std::size_t epoch) {  // PSNR/SSIM on the test split, and a grid of the first predictions
        if (!writer) return;
        const std::size_t ns = std::min(cfg.samples, test.size());
        io::ImageGrid sheet{.title = "epoch " + std::to_string(epoch) + ", " + title + ": test pairs", .columns = 3,
                            .scale = std::max<std::size_t>(1, 256 / std::max(H, W))};
        std::vector<io::Image8> cells(3 * ns, io::Image8{W, H, 3, std::vector<std::uint8_t>(W * H * 3)});
        metrics = vision::evaluate_view_synthesis(*net, test, cfg.eval, &pool, Rng(cfg.seed).split(200).split(epoch),
                                                  [&](std::size_t k, int, const auto& in, const auto& tgt, const auto& pred, std::size_t b) {
            if (k >= ns) return;
            const std::array parts{&in, &tgt, &pred};
            for (std::size_t p = 0; p < 3; ++p)
                for (std::size_t y = 0; y < H; ++y)
                    for (std::size_t x = 0; x < W * 3; ++x)
                        cells[3 * k + p].pixels[y * W * 3 + x] = std::uint8_t(std::clamp((*parts[p])(b, y, x / 3, x % 3), 0.f, 1.f) * 255.f + 0.5f);
        });
        static constexpr const char* captions[3] = {"input view", "target view", "prediction"};
        for (std::size_t i = 0; i < cells.size(); ++i) sheet.add(cells[i], i < 3 ? captions[i] : "");  // captions on the first row
        char name[32];
        std::snprintf(name, sizeof name, "epoch_%03zu", epoch);
        if (ns) sheet.write_png(fs::path(cfg.out) / "samples" / (std::string(name) + ".png")), sheet.write_svg(fs::path(cfg.out) / "samples" / (std::string(name) + ".svg"));
        log.add({{"step", trainer.step()}, {"epoch", epoch}, {"test_psnr", metrics.psnr}, {"test_ssim", metrics.ssim},
                 {"test_images", metrics.images}, {"eval_mode", cfg.eval.train_mode ? "train" : "inference"}});
        plot_curves(log, cfg.out, title);
        bar.interrupt();
        std::fprintf(stderr, "epoch %zu: test PSNR %.2f dB, SSIM %.4f over %zu pairs\n", epoch, metrics.psnr, metrics.ssim, metrics.images);
    };

    const auto t0 = std::chrono::steady_clock::now();
    const std::uint64_t first = trainer.step();
    double window = 0;
    std::size_t in_window = 0;
    while (trainer.step() < limit) {
        const auto s = trainer.train_step(train);
        window += s.loss, ++in_window;
        const std::uint64_t t = trainer.step();
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double ips = double((t - first) * cfg.train.batch) / secs;
        if (bar.due()) {
            char extra[96];
            std::snprintf(extra, sizeof extra, "loss %.5f  %.1f images/s", s.loss, ips);
            bar.show(t, extra);
        }
        if (writer && (t % cfg.log_every == 0 || t == limit)) {
            log.add({{"step", t}, {"epoch", trainer.epoch()}, {"loss", window / double(in_window)}, {"lr", s.lr}, {"images_per_s", ips}});
            window = 0, in_window = 0;
        }
        if (t % trainer.steps_per_epoch() == 0 || t == limit) evaluate(std::size_t((t + trainer.steps_per_epoch() - 1) / trainer.steps_per_epoch()));
        if (t % cfg.checkpoint_every == 0 || t == limit) trainer.save(ckpt, {{"config", io::to_json(cfg)}});
    }
    if (first == limit) evaluate(trainer.epoch());  // nothing left to train: evaluate what the checkpoint holds
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!writer) return 0;

    // Summary: the scale of this run next to the thesis's, JSON and markdown.
    const TableRow* row = nullptr;
    for (const auto& r : table3) row = cfg.net == r.net ? &r : row;
    const double epochs_run = double(trainer.step()) / double(trainer.steps_per_epoch());
    char scale[400];
    std::snprintf(scale, sizeof scale, "%s preset at %zux%zu, %zu training pairs, %.2f of %zu epochs (%llu steps of batch %zu), "
                  "%zu test pairs; the thesis trained the paper preset on 20,000 pairs (224x224, 50 epochs) or the LDI split (128x384, 150 epochs)",
                  cfg.preset.c_str(), H, W, train.size(), epochs_run, cfg.train.epochs, (unsigned long long)trainer.step(), cfg.train.batch, metrics.images);
    io::Json thesis = io::Json::array();
    for (int d = 0; d < 3; ++d) thesis.push_back({{"set", table3_sets[d]}, {"lpips", row->v[d][0]}, {"ssim", row->v[d][1]}, {"psnr", row->v[d][2]}});
    const io::Json summary = {{"program", "train_view_synthesis"}, {"net", cfg.net}, {"preset", cfg.preset}, {"resolution", cfg.resolution},
                              {"parameters", parameter_count(*net)}, {"scale", scale}, {"data", cfg.data}, {"baseline_m", folder.info(0).baseline},
                              {"threads", pool.size()}, {"mpi_ranks", group.size}, {"steps", trainer.step()}, {"seconds_this_session", secs},
                              {"test", {{"psnr", metrics.psnr}, {"ssim", metrics.ssim}, {"lpips", nullptr}, {"images", metrics.images},
                                        {"mode", cfg.eval.train_mode ? "train (the thesis code's)" : "inference"}}},
                              {"lpips_note", "not computed: VGG16/LPIPS weights cannot be downloaded here (Decision 10)"},
                              {"thesis_table_iii", thesis}, {"config", io::to_json(cfg)}};
    io::write_file_atomic(fs::path(cfg.out) / "summary.json", summary.dump(2) + "\n");
    std::string md = "# View synthesis: " + cfg.net + " (" + cfg.preset + " preset, " + cfg.resolution + ")\n\nScale: " + scale + ".\n\n";
    char line[256];
    std::snprintf(line, sizeof line, "| this run (%s, baseline %.2f m) | not computed | %.3f | %.1f |\n", cfg.data.c_str(), folder.info(0).baseline,
                  metrics.ssim, metrics.psnr);
    md += "| | LPIPS | SSIM | PSNR (dB) |\n|---|---|---|---|\n" + std::string(line);
    for (int d = 0; d < 3; ++d) {
        std::snprintf(line, sizeof line, "| thesis Table III: %s | %.3f | %.3f | %.1f |\n", table3_sets[d], row->v[d][0], row->v[d][1], row->v[d][2]);
        md += line;
    }
    md += "\nLPIPS needs VGG16/LPIPS weights that cannot be downloaded here (Decision 10). Evaluation in " +
          std::string(cfg.eval.train_mode ? "train mode (the thesis code's)" : "inference mode") + ".\n";
    io::write_file_atomic(fs::path(cfg.out) / "summary.md", md);
    std::printf("done: step %llu, test PSNR %.2f dB, SSIM %.4f; %s/summary.md\n", (unsigned long long)trainer.step(), metrics.psnr, metrics.ssim, cfg.out.c_str());
    return 0;
}

template <class Image>
int run_net(const TrainConfig& cfg, bool quiet, const DataParallel& group)
{
    const std::string k = cfg.net + "/" + cfg.preset;
    if (k == "swin_unet/cpu") return run<SwinUNetCpu<Image>>(cfg, quiet, group);
    if (k == "swin_unet/paper") return run<SwinUNetPaper<Image>>(cfg, quiet, group);
    if (k == "swin_ed/cpu") return run<SwinEncoderDecoderCpu<Image>>(cfg, quiet, group);
    if (k == "swin_ed/paper") return run<SwinEncoderDecoderPaper<Image>>(cfg, quiet, group);
    if (k == "cnn_unet/cpu") return run<CnnUNetCpu<Image>>(cfg, quiet, group);
    if (k == "cnn_unet/paper") return run<CnnUNetPaper<Image>>(cfg, quiet, group);
    if (k == "cnn_ed/cpu") return run<CnnEncoderDecoderCpu<Image>>(cfg, quiet, group);
    if (k == "cnn_ed/paper") return run<CnnEncoderDecoderPaper<Image>>(cfg, quiet, group);
    throw io::Error("unknown_key", "config", "net/preset '" + k + "': net is swin_unet, swin_ed, cnn_unet or cnn_ed; preset cpu or paper");
}

int train(int argc, char** argv, const DataParallel& group)
{
    auto cfg = io::config_from_string<TrainConfig>(embedded_config);
    const bool quiet = cli::parse(cfg, argc, argv,
                                  {"train_view_synthesis",
                                   "trains a view-synthesis net (swin_unet, swin_ed, cnn_unet, cnn_ed; cpu or paper preset) on a stereo\n"
                                   "dataset folder (thesis Table III), bidirectionally; writes log.jsonl, checkpoint.bin (a re-run resumes),\n"
                                   "samples/epoch_NNN.png (input | target | prediction), loss.png, test_psnr.png (each also .svg),\n"
                                   "summary.json and summary.md to --out. Under mpirun -np N the N ranks train data-parallel\n"
                                   "(train.batch is the global batch; --data and --out on a file system every rank sees).",
                                   "train_view_synthesis --data=data/stereo64/baseline_0.50m --net=swin_unet --train.epochs=5 --train.warmup_epochs=1\n"
                                   "mpirun -np 2 train_view_synthesis --data=data/stereo64/baseline_0.50m --threads=1"})
                           .quiet;
    if (cfg.resolution == "64x64") return run_net<Shape<64, 64, 3>>(cfg, quiet, group);
    // Each size is 8 more instantiations of the nets (minutes of compile time): the thesis's
    // Table III sizes are built with -DPARALLAX_VS_ALL_SIZES=1 (e.g. CXXFLAGS at configure time).
#if defined(PARALLAX_VS_ALL_SIZES)
    if (cfg.resolution == "224x224") return run_net<Shape<224, 224, 3>>(cfg, quiet, group);
    if (cfg.resolution == "128x384") return run_net<Shape<128, 384, 3>>(cfg, quiet, group);
    throw io::Error("unknown_key", "config", "resolution '" + cfg.resolution + "': compiled sizes are 64x64, 224x224 and 128x384");
#else
    throw io::Error("unknown_key", "config", "resolution '" + cfg.resolution +
                                                 "': this build has 64x64 only; rebuild with -DPARALLAX_VS_ALL_SIZES=1 for 224x224 and 128x384");
#endif
}

int main(int argc, char** argv)
{
    return cli::run("train_view_synthesis", argc, argv, [&](const cli::World* world) { return train(argc, argv, cli::data_parallel(world)); });
}
