// examples/reproduce_view_synthesis.cpp: the view-synthesis tables of the thesis, re-run at a stated scale.
//
// --study=architectures: Table III (the four nets on every baseline_* folder under --data, and the indoor
// folder of --indoor when given); augmentation: Table VI for --net (all techniques with data grafting on,
// then without colour jitter, without flip, left-to-right only, without grafting); loss: Table VII for
// --net (Smooth L1, L1, L2); depth: Table II's protocol on the first dataset (left view + predicted right
// view -> two-way SGM -> depth against the renderer's depth, the real right view as the reference row).
// Every table has three rows that need no learning, on the same test pairs and metric code: copy the
// input view, shift it by the training set's median disparity, warp it by the true disparity.
// Each setup trains in <out>/runs/<key>/ (checkpoint.bin, result.json); --time_budget stops at a
// checkpoint and a re-run with the same --out resumes exactly, so the report is the same as an
// uninterrupted run's. Writes <out>/<study>.md, <out>/<study>.json and <out>/figures/<study>_*.png.
// Under mpirun (built with MPI) each rank trains every N-th setup and rank 0 gathers the rows (no shared
// file system needed for them) and writes the report, the same report as one process's.
//   mpirun -np 4 reproduce_view_synthesis --study=architectures --data=/tmp/stereo64 --threads=1
//   make_stereo_dataset --size=64 --train=5000 --test=1000 --out=/tmp/stereo64
//   reproduce_view_synthesis --study=architectures --data=/tmp/stereo64 --epochs=8 --out=results/view_synthesis
#include "cli.hpp"

#include "parallax/io/atomic_file.hpp"
#include "parallax/io/json_config.hpp"
#include "parallax/io/png.hpp"
#include "parallax/io/plot.hpp"
#include "parallax/io/read_file.hpp"
#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/nets/cnn_unet.hpp"
#include "parallax/nets/swin_encoder_decoder.hpp"
#include "parallax/nets/swin_unet.hpp"
#include "parallax/vision/depth_eval.hpp"
#include "parallax/vision/depth_metrics.hpp"
#include "parallax/vision/kitti_raw.hpp"
#include "parallax/vision/kitti_splits.hpp"
#include "parallax/vision/stereo_loader.hpp"
#include "parallax/vision/view_synthesis_trainer.hpp"
#if PARALLAX_EXAMPLES_MPI
#include "parallax/dist/mpi.hpp"
#endif

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <span>

using namespace parallax;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct StudyConfig {
    std::string study = "architectures";  // architectures | augmentation | loss | depth
    std::string data = "/tmp/stereo64";   // a make_stereo_dataset --out: baseline_*/ folders
    std::string indoor;                   // a dataset folder of --scene=indoor (architectures only)
    std::vector<std::string> nets{"swin_unet", "cnn_unet", "swin_ed", "cnn_ed"};  // architectures, depth
    std::string net = "cnn_ed";           // augmentation, loss (the thesis ran swin_unet)
    std::string preset = "cpu", resolution = "64x64", out = "results/view_synthesis";
    std::vector<std::size_t> pairs{0, 0};  // first N train / test pairs of each split; 0: all
    std::size_t epochs = 8, warmup_epochs = 1;
    double time_budget = 0;  // seconds this session may train (0: no limit); at least one step is taken
    std::size_t curve_images = 100;  // test pairs scored after every epoch for the curve
    std::size_t figure_pairs = 4;
    std::size_t threads = 0;
    std::uint64_t seed = 1;
    int num_disparities = 32;  // depth study: SGM range at the working size
    std::string kitti;         // depth study: a KITTI raw root for Table II's real-pair row (none: the report says "needs KITTI")
    std::string kitti_split = "eigen";  // eigen, or a Monodepth2-style split file
    std::size_t kitti_limit = 0;        // first N frames of the split (0: all)
    int kitti_disparities = 64;         // SGM range on KITTI (eval_depth's default)
    bool eval_train_mode = false;  // Decision 4: true scores as the thesis code (batch statistics, DropPath on)
    vision::ViewSynthesisTrainOptions train;
    template <class V>
    void fields(V& v)
    {
        v("study", study), v("data", data), v("indoor", indoor), v("nets", nets), v("net", net), v("preset", preset);
        v("resolution", resolution), v("out", out), v("pairs", pairs), v("epochs", epochs), v("warmup_epochs", warmup_epochs);
        v("time_budget", time_budget), v("curve_images", curve_images), v("figure_pairs", figure_pairs), v("threads", threads);
        v("seed", seed), v("num_disparities", num_disparities), v("kitti", kitti), v("kitti_split", kitti_split), v("kitti_limit", kitti_limit);
        v("kitti_disparities", kitti_disparities), v("eval_train_mode", eval_train_mode), v("train", train);
    }
};

// The thesis's numbers (LPIPS, SSIM, PSNR). Table III at 224x224 (0.5 m, 1.0 m); Tables VI on the LDI split.
struct ThesisRow { const char* key; double v[2][3]; };
constexpr ThesisRow table3[] = {{"swin_unet", {{0.197, 0.752, 21.2}, {0.260, 0.694, 19.6}}},
                                {"cnn_unet", {{0.196, 0.754, 21.1}, {0.304, 0.681, 18.4}}},
                                {"swin_ed", {{0.232, 0.769, 21.5}, {0.311, 0.716, 20.3}}},
                                {"cnn_ed", {{0.411, 0.624, 19.4}, {0.464, 0.591, 17.3}}}};
constexpr ThesisRow table6[] = {{"all", {{0.163, 0.790, 20.8}}}, {"no_color", {{0.169, 0.777, 20.7}}}, {"no_flip", {{0.164, 0.782, 20.7}}},
                                {"left_to_right", {{0.148, 0.800, 21.0}}}, {"no_graft", {{0.145, 0.792, 21.0}}}};
// Table II (Abs Rel, Sq Rel, RMSE, RMSE log, d1, d2, d3), KITTI Eigen split, 60 epochs.
struct ThesisDepth { const char* key; double v[7]; };
constexpr ThesisDepth table2[] = {{"swin_unet", {0.199, 2.196, 6.976, 0.425, 0.707, 0.887, 0.945}},
                                  {"cnn_unet", {0.211, 2.519, 7.228, 0.451, 0.701, 0.878, 0.937}},
                                  {"swin_ed", {0.202, 2.075, 7.086, 0.427, 0.690, 0.880, 0.941}},
                                  {"cnn_ed", {0.232, 2.588, 7.940, 0.497, 0.629, 0.846, 0.925}},
                                  {"real_right", {0.136, 2.120, 5.954, 0.435, 0.857, 0.930, 0.955}}};

// One training run of a table: a net on a dataset with a variant of the training options.
struct Setup {
    std::string net, dataset, variant;  // dataset: a folder; variant: a row name of the study
    vision::ViewSynthesisTrainOptions train;
    std::string key;  // the run folder's name
};

// The first n pairs of a split: the trainer and the evaluator only need size() and load_batch().
template <std::size_t H, std::size_t W>
struct Subset {
    const vision::StereoLoader<H, W>* loader;
    std::size_t n;
    std::size_t size() const noexcept { return n; }
    template <class... A>
    void load_batch(A&&... a) const { loader->load_batch(std::forward<A>(a)...); }
};

// One test pair, as the tables score it: input view, the other view, and the left view's depth.
struct TestPair {
    vision::Image<float> left, right, depth;  // [0, 1] RGB; metres, 0 where none
};

vision::Image<float> to_float(const vision::Image<std::uint8_t>& im)
{
    vision::Image<float> f(im.width(), im.height(), im.channels());
    for (std::size_t i = 0; i < im.size(); ++i) f.data()[i] = float(im.data()[i]) / 255.f;
    return f;
}
// Row x + s of `src` with linear interpolation, clamped at the borders.
void sample_row(const vision::Image<float>& src, std::size_t y, float xs, float* out)
{
    const std::size_t w = src.width(), c = src.channels();
    xs = std::clamp(xs, 0.f, float(w - 1));
    const std::size_t x0 = std::size_t(xs), x1 = std::min(x0 + 1, w - 1);
    const float a = xs - float(x0);
    for (std::size_t k = 0; k < c; ++k) out[k] = (1 - a) * src(y, x0, k) + a * src(y, x1, k);
}

// The reference predictions. Direction 0 predicts the right view: a left pixel x lands at x - d in the
// right view (the right camera sits at +x). The shift moves the whole image by the median disparity.
vision::Image<float> shift_view(const TestPair& p, int direction, float d)
{
    const auto& src = direction == 0 ? p.left : p.right;
    vision::Image<float> out(src.width(), src.height(), 3);
    for (std::size_t y = 0; y < src.height(); ++y)
        for (std::size_t x = 0; x < src.width(); ++x) sample_row(src, y, float(x) + (direction == 0 ? d : -d), &out(y, x));
    return out;
}
// The true-disparity warp. Right view (direction 0): forward splat of the left view with its depth,
// nearest pixel, the nearer surface wins; holes (disocclusions and the border the left view never
// saw) take the farther of the nearest filled neighbours on the row, the background. Left view
// (direction 1): backward warp of the right view with the left depth (the target's own depth, so no
// holes; pixels the right camera cannot see take the colour of what hides them).
vision::Image<float> warp_view(const TestPair& p, int direction, float fx, float baseline)
{
    const std::size_t w = p.left.width(), h = p.left.height();
    auto disparity = [&](std::size_t y, std::size_t x) { const float z = p.depth(y, x); return z > 0 ? fx * baseline / z : 0.f; };
    vision::Image<float> out(w, h, 3);
    if (direction == 1) {
        for (std::size_t y = 0; y < h; ++y)
            for (std::size_t x = 0; x < w; ++x) sample_row(p.right, y, float(x) - disparity(y, x), &out(y, x));
        return out;
    }
    for (std::size_t y = 0; y < h; ++y) {
        std::vector<float> best(w, -1.f);
        for (std::size_t x = 0; x < w; ++x) {
            const float d = disparity(y, x);
            const long xr = std::lround(float(x) - d);
            if (xr < 0 || xr >= long(w) || d <= best[std::size_t(xr)]) continue;
            best[std::size_t(xr)] = d;
            for (int c = 0; c < 3; ++c) out(y, std::size_t(xr), c) = p.left(y, x, c);
        }
        for (std::size_t x = 0; x < w; ++x) {
            if (best[x] >= 0) continue;
            long l = long(x) - 1, r = long(x) + 1;
            while (l >= 0 && best[std::size_t(l)] < 0) --l;
            while (r < long(w) && best[std::size_t(r)] < 0) ++r;
            const bool use_l = l >= 0 && (r >= long(w) || best[std::size_t(l)] <= best[std::size_t(r)]);
            if (l < 0 && r >= long(w)) continue;  // nothing on the row: stays black
            for (int c = 0; c < 3; ++c) out(y, x, c) = out(y, std::size_t(use_l ? l : r), c);
        }
    }
    return out;
}

struct Scores {
    double psnr = 0, ssim = 0;
    std::size_t images = 0;
};
io::Json to_json(const Scores& s) { return {{"psnr", s.psnr}, {"ssim", s.ssim}, {"lpips", nullptr}, {"images", s.images}}; }

// One dataset: its folder, the test pairs with depth (for the references), the training median disparity.
struct Dataset {
    std::string path, name;
    std::unique_ptr<vision::StereoFolder> folder;
    std::vector<TestPair> test;
    double baseline = 0, median_disparity = 0;
    std::size_t n_train = 0, n_test = 0;
};

Dataset open_dataset(const std::string& path, const StudyConfig& cfg)
{
    Dataset d;
    d.path = path;
    d.name = fs::path(path).filename().string();
    if (fs::path(path).parent_path().filename().string().find("indoor") != std::string::npos) d.name = "indoor_" + d.name;
    d.folder = std::make_unique<vision::StereoFolder>(path);
    const auto tr = d.folder->indices("train"), te = d.folder->indices("test");
    d.n_train = cfg.pairs.size() > 0 && cfg.pairs[0] ? std::min(cfg.pairs[0], tr.size()) : tr.size();
    d.n_test = cfg.pairs.size() > 1 && cfg.pairs[1] ? std::min(cfg.pairs[1], te.size()) : te.size();
    if (d.n_train < cfg.pairs[0] || d.n_test < cfg.pairs[1])
        throw io::Error("missing", path + "/manifest.json", "--pairs asks for more pairs than the folder has (" + std::to_string(tr.size()) +
                                                                 " train, " + std::to_string(te.size()) + " test)");
    d.baseline = d.folder->info(tr.at(0)).baseline;
    // The median over every pixel of the training pairs' left views (sky counts as 0 px), from a
    // histogram of 1/64 px bins: the one constant shift that a net that learned no geometry could at best apply.
    std::vector<std::uint64_t> hist(64 * 256, 0);
    std::uint64_t total = 0;
    for (std::size_t k = 0; k < d.n_train; ++k) {
        const auto s = d.folder->load(tr[k], true);
        for (const float z : s.depth.pixels()) {
            const double disp = z > 0 ? d.folder->fx() * d.baseline / z : 0;
            ++hist[std::min<std::size_t>(hist.size() - 1, std::size_t(disp * 64))], ++total;
        }
    }
    std::uint64_t run = 0;
    for (std::size_t b = 0; b < hist.size(); ++b)
        if ((run += hist[b]) * 2 >= total) { d.median_disparity = (double(b) + 0.5) / 64; break; }
    for (std::size_t k = 0; k < d.n_test; ++k) {
        const auto s = d.folder->load(te[k], true);
        d.test.push_back({to_float(s.left), to_float(s.right), s.depth});
    }
    return d;
}

// The three rows that need no learning, scored with the same code and direction alternation as the nets.
io::Json reference_rows(const Dataset& d)
{
    Scores s[3];
    for (std::size_t k = 0; k < d.test.size(); ++k) {
        const auto& p = d.test[k];
        const int dir = int(k % 2);  // as evaluate_view_synthesis: even pairs left -> right
        const auto& input = dir == 0 ? p.left : p.right;
        const auto& target = dir == 0 ? p.right : p.left;
        const vision::Image<float> preds[3] = {input, shift_view(p, dir, float(d.median_disparity)),
                                               warp_view(p, dir, float(d.folder->fx()), float(d.baseline))};
        for (int r = 0; r < 3; ++r) {
            s[r].psnr += vision::psnr(preds[r].view(), target.view()) / double(d.test.size());
            s[r].ssim += vision::ssim(preds[r].view(), target.view()) / double(d.test.size());
            s[r].images = d.test.size();
        }
    }
    char shift[96];
    std::snprintf(shift, sizeof shift, "shift by the training median disparity (%.2f px)", d.median_disparity);
    return io::Json::array({{{"row", "copy the input view"}, {"reference", "copy"}, {"test", to_json(s[0])}},
                            {{"row", shift}, {"reference", "median_shift"}, {"median_disparity_px", d.median_disparity}, {"test", to_json(s[1])}},
                            {{"row", "warp by the true disparity (renderer depth)"}, {"reference", "true_warp"}, {"test", to_json(s[2])}}});
}

// Table II's protocol on one pair: depth of the left view from (left, right) by two-way SGM.
vision::DepthErrors depth_of(vision::StereoDepth& sd, const Dataset& d, const TestPair& p, vision::ImageView<const float> right, ThreadPool* pool)
{
    // x 255, truncated, as the thesis code
    const auto l8 = vision::to_u8(p.left.view()), r8 = vision::to_u8(right);
    const auto z = sd.depth(l8.view(), r8.view(), d.folder->fx(), d.baseline, p.depth.width(), p.depth.height(), pool);
    return vision::depth_errors(p.depth.view(), z.view(), {.crop = vision::DepthCrop::none});
}
io::Json to_json(const vision::DepthErrors& e)
{
    return {{"abs_rel", e.abs_rel}, {"sq_rel", e.sq_rel}, {"rmse", e.rmse}, {"rmse_log", e.rmse_log}, {"a1", e.a1}, {"a2", e.a2}, {"a3", e.a3}};
}
vision::StereoDepth make_stereo_depth(const StudyConfig& cfg) { return vision::StereoDepth({.sgm = {.num_disparities = cfg.num_disparities}}); }

io::Json depth_reference_rows(const StudyConfig& cfg, const Dataset& d, ThreadPool* pool)
{
    auto sd = make_stereo_depth(cfg);
    vision::DepthErrorMean m[3];
    for (const auto& p : d.test) {
        m[0].add(depth_of(sd, d, p, p.right.view(), pool));
        m[1].add(depth_of(sd, d, p, shift_view(p, 0, float(d.median_disparity)).view(), pool));
        m[2].add(depth_of(sd, d, p, warp_view(p, 0, float(d.folder->fx()), float(d.baseline)).view(), pool));
    }
    return io::Json::array({{{"row", "real right view (the thesis's stereo matching row)"}, {"reference", "real_right"}, {"depth", to_json(m[0].mean())}},
                            {{"row", "right view shifted by the median disparity"}, {"reference", "median_shift"}, {"depth", to_json(m[1].mean())}},
                            {{"row", "right view warped by the true disparity"}, {"reference", "true_warp"}, {"depth", to_json(m[2].mean())}}});
}

// Input | prediction | truth | error (|pred - truth| averaged over channels, x4), upscaled 3x, one row per pair.
void write_figure(const fs::path& file, const std::vector<std::array<vision::Image<float>, 3>>& rows)
{
    if (rows.empty()) return;
    const std::size_t w = rows[0][0].width(), h = rows[0][0].height(), up = 3, gap = 4, cw = w * up + gap;
    io::Image8 img{4 * cw, rows.size() * (h * up + gap), 3, {}};
    img.pixels.assign(img.width * img.height * 3, 255);
    for (std::size_t r = 0; r < rows.size(); ++r)
        for (std::size_t col = 0; col < 4; ++col)
            for (std::size_t y = 0; y < h * up; ++y)
                for (std::size_t x = 0; x < w * up; ++x)
                    for (std::size_t c = 0; c < 3; ++c) {
                        const std::size_t sy = y / up, sx = x / up;
                        float v;
                        if (col < 3) v = rows[r][col == 0 ? 0 : col == 1 ? 1 : 2](sy, sx, c);
                        else {
                            v = 0;
                            for (std::size_t k = 0; k < 3; ++k) v += std::abs(rows[r][1](sy, sx, k) - rows[r][2](sy, sx, k)) * 4 / 3;
                        }
                        img.pixels[((r * (h * up + gap) + y) * img.width + col * cw + x) * 3 + c] = std::uint8_t(std::clamp(v, 0.f, 1.f) * 255.f + 0.5f);
                    }
    io::write_png(file, img);
}

// The training-loss curves of a study: mean training loss per epoch, one labelled series per setup
// (io/plot.hpp: numbered axes, legend; .png and .svg).
void write_curves(const fs::path& file, const std::vector<io::Series>& curves)
{
    io::Plot plot{.title = "Training loss per epoch", .x_label = "epoch", .y_label = "mean training loss", .x_min = 0, .y_min = 0};
    for (const auto& c : curves) plot.add_series(c);
    plot.write_png(fs::path(file).replace_extension(".png"));
    plot.write_svg(fs::path(file).replace_extension(".svg"));
}

// Trains (or resumes) one setup until it is done or the session's budget is spent, then scores it.
// Returns the row, or null when stopped.
template <class Net>
io::Json run_setup(const StudyConfig& cfg, const Setup& s, const Dataset& d, ThreadPool& pool, Clock::time_point session_start)
{
    constexpr std::size_t H = Net::in_shape::dim(0), W = Net::in_shape::dim(1);
    const fs::path dir = fs::path(cfg.out) / "runs" / s.key, ckpt = dir / "checkpoint.bin", result = dir / "result.json";
    const vision::StereoLoader<H, W> train_all(*d.folder, "train", false, &pool), test_all(*d.folder, "test", false, &pool);
    const Subset<H, W> train{&train_all, d.n_train}, test{&test_all, d.n_test};
    auto depth_row = [&](const Net& n) {  // left -> right predictions of every test pair through SGM
        auto sd = make_stereo_depth(cfg);
        vision::DepthErrorMean dm;
        Tensor<typename Net::in_shape> left, right, pred;
        typename Net::Cache cache;
        for (std::size_t first = 0; first < d.n_test; first += 8) {
            std::vector<std::size_t> ks;
            for (std::size_t k = first; k < std::min(d.n_test, first + 8); ++k) ks.push_back(k);
            test.load_batch(std::span<const std::size_t>(ks), left, right, &pool);
            Context ctx{Mode::eval, &pool, Rng(cfg.seed)};
            n.forward(left, 0.f, pred, cache, ctx);
            for (std::size_t b = 0; b < ks.size(); ++b) dm.add(depth_of(sd, d, d.test[ks[b]], vision::view_of(pred, b), &pool));
        }
        return to_json(dm.mean());
    };
    auto net = std::make_unique<Net>();
    Rng init = Rng(cfg.seed).split(100);
    net->init(init);
    vision::ViewSynthesisTrainer trainer(*net, s.train, train.size(), cfg.seed, &pool);
    // A net trained left -> right only (no direction token) is also scored in the one direction it knows.
    auto left_to_right_row = [&](const Net& n) {
        vision::ViewSynthesisEvalOptions l2r;
        l2r.train_mode = cfg.eval_train_mode;
        l2r.left_to_right_only = true;
        const auto m = vision::evaluate_view_synthesis(n, test, l2r, &pool, Rng(cfg.seed).split(200));
        return to_json(Scores{m.psnr, m.ssim, m.images});
    };
    const bool one_direction = !s.train.bidirectional;
    if (fs::exists(result)) {  // done; a later study (depth) or report (left -> right scores) uses its kept weights
        io::Json row = io::read_json(result);
        const bool want_depth = cfg.study == "depth" && !row.contains("depth");
        const bool want_l2r = one_direction && !row.contains("test_left_to_right");
        if (want_depth || want_l2r) {
            if (!fs::exists(ckpt))
                throw io::Error("missing", ckpt.string(), "scoring this finished run again needs its weights; delete " + result.string() + " to train it again");
            trainer.load(ckpt);
            if (want_depth) row["depth"] = depth_row(*net);
            if (want_l2r) row["test_left_to_right"] = left_to_right_row(*net);
            io::write_file_atomic(result, row.dump(1) + "\n");
        }
        return row;
    }
    fs::create_directories(dir);
    io::Json identity = {{"net", s.net}, {"preset", cfg.preset}, {"resolution", cfg.resolution}, {"dataset", d.path}, {"variant", s.variant},
                               {"pairs", {d.n_train, d.n_test}}, {"seed", cfg.seed}, {"train", io::to_json(s.train)}};
    if (cfg.eval_train_mode) identity["eval"] = "train mode";
    io::Json state = {{"curve", io::Json::array()}, {"loss_sum", 0.0}, {"loss_n", 0}, {"seconds", 0.0}, {"sessions", 0}};
    if (fs::exists(ckpt)) {
        io::Json meta = trainer.load(ckpt);
        if (meta.value("setup", io::Json()) != identity)
            throw io::Error("format", ckpt.string(), "this run folder holds a run of other settings; choose another --out or delete it");
        state = meta.at("state");
        std::printf("  resumed %s at step %llu\n", s.key.c_str(), (unsigned long long)trainer.step());
    }
    state["sessions"] = state["sessions"].get<int>() + 1;
    const auto t0 = Clock::now();
    const double seconds_before = state["seconds"].get<double>();
    auto save = [&] {
        state["seconds"] = seconds_before + std::chrono::duration<double>(Clock::now() - t0).count();
        trainer.save(ckpt, {{"setup", identity}, {"state", state}});
    };
    vision::ViewSynthesisEvalOptions eval;
    eval.train_mode = cfg.eval_train_mode;
    std::printf("  %s: %zu parameters, %zu train / %zu test pairs, %llu steps\n", s.key.c_str(), parameter_count(*net), train.size(), test.size(),
                (unsigned long long)trainer.total_steps());
    while (trainer.step() < trainer.total_steps()) {
        const auto r = trainer.train_step(train);
        state["loss_sum"] = state["loss_sum"].get<double>() + r.loss;
        state["loss_n"] = state["loss_n"].get<std::size_t>() + 1;
        if (trainer.step() % trainer.steps_per_epoch() == 0) {  // an epoch ends: a point of the curve
            eval.images = cfg.curve_images;
            const auto m = vision::evaluate_view_synthesis(*net, test, eval, &pool, Rng(cfg.seed).split(200));
            state["curve"].push_back({{"epoch", trainer.epoch()}, {"train_loss", state["loss_sum"].get<double>() / state["loss_n"].get<double>()},
                                      {"lr", r.lr}, {"test_psnr", m.psnr}, {"test_ssim", m.ssim}, {"test_images", m.images}});
            state["loss_sum"] = 0.0, state["loss_n"] = 0;
            std::printf("    epoch %zu: loss %.5f, test PSNR %.2f dB (first %zu pairs)\n", trainer.epoch(),
                        state["curve"].back()["train_loss"].get<double>(), m.psnr, m.images);
            std::fflush(stdout);
            save();
        }
        const double used = std::chrono::duration<double>(Clock::now() - session_start).count();
        if (cfg.time_budget > 0 && used >= cfg.time_budget && trainer.step() < trainer.total_steps()) {
            save();
            std::printf("  time budget spent: %s stopped at step %llu of %llu (checkpoint saved)\n", s.key.c_str(),
                        (unsigned long long)trainer.step(), (unsigned long long)trainer.total_steps());
            return nullptr;
        }
    }
    save();
    // The full test split, and the figure of the first pairs (alternating directions, as the scores).
    std::vector<std::array<vision::Image<float>, 3>> fig;
    eval.images = 0;
    const auto m = vision::evaluate_view_synthesis(*net, test, eval, &pool, Rng(cfg.seed).split(200),
                                                   [&](std::size_t k, int, const auto& in, const auto& tgt, const auto& pred, std::size_t b) {
        if (k >= cfg.figure_pairs) return;
        if (fig.size() <= k) fig.resize(k + 1);
        fig[k] = std::array{vision::Image<float>(vision::view_of(in, b)), vision::Image<float>(vision::view_of(pred, b)),
                            vision::Image<float>(vision::view_of(tgt, b))};
    });
    fs::create_directories(fs::path(cfg.out) / "figures");
    const std::string figure = "figures/" + cfg.study + "_" + s.key + ".png";
    write_figure(fs::path(cfg.out) / figure, fig);
    io::Json row = {{"net", s.net}, {"dataset", d.name}, {"variant", s.variant}, {"parameters", parameter_count(*net)},
                    {"test", to_json(Scores{m.psnr, m.ssim, m.images})}, {"curve", state["curve"]}, {"steps", trainer.step()},
                    {"epochs", cfg.epochs}, {"figure", figure}};
    if (cfg.study == "depth") row["depth"] = depth_row(*net);
    if (one_direction) row["test_left_to_right"] = left_to_right_row(*net);
    row["timing"] = {{"train_seconds", state["seconds"]}, {"sessions", state["sessions"]}};
    io::write_file_atomic(result, row.dump(1) + "\n");
    // result.json marks the setup done; the final weights stay (git ignores them) for a later depth study.
    return row;
}

// A setup's row when an earlier setup of this session was stopped by the budget: its result.json if a
// previous session finished it (for the depth study, with its depth row), else null (not finished).
io::Json finished_row(const StudyConfig& cfg, const Setup& s)
{
    const fs::path result = fs::path(cfg.out) / "runs" / s.key / "result.json";
    if (!fs::exists(result)) return {};
    const io::Json row = io::read_json(result);
    return cfg.study == "depth" && !row.contains("depth") ? io::Json() : row;
}

using Runner = std::function<io::Json(const StudyConfig&, const Setup&, const Dataset&, ThreadPool&, Clock::time_point)>;

template <class Image>
Runner runner_for(const std::string& net, const std::string& preset)
{
    const std::string k = net + "/" + preset;
    if (k == "swin_unet/cpu") return run_setup<SwinUNetCpu<Image>>;
    if (k == "swin_ed/cpu") return run_setup<SwinEncoderDecoderCpu<Image>>;
    if (k == "cnn_unet/cpu") return run_setup<CnnUNetCpu<Image>>;
    if (k == "cnn_ed/cpu") return run_setup<CnnEncoderDecoderCpu<Image>>;
#if defined(PARALLAX_VS_ALL_SIZES)
    if (k == "swin_unet/paper") return run_setup<SwinUNetPaper<Image>>;
    if (k == "swin_ed/paper") return run_setup<SwinEncoderDecoderPaper<Image>>;
    if (k == "cnn_unet/paper") return run_setup<CnnUNetPaper<Image>>;
    if (k == "cnn_ed/paper") return run_setup<CnnEncoderDecoderPaper<Image>>;
#endif
    throw io::Error("unknown_key", "command line", "net/preset '" + k + "': nets are swin_unet, swin_ed, cnn_unet, cnn_ed; presets cpu "
                                                   "(and paper when built with -DPARALLAX_VS_ALL_SIZES=1)");
}

Runner runner(const std::string& net, const StudyConfig& cfg)
{
    if (cfg.resolution == "64x64") return runner_for<Shape<64, 64, 3>>(net, cfg.preset);
    // Each size is 4 to 8 more instantiations of the nets (minutes of compile time), so only on request.
#if defined(PARALLAX_VS_ALL_SIZES)
    if (cfg.resolution == "224x224") return runner_for<Shape<224, 224, 3>>(net, cfg.preset);
#endif
    throw io::Error("unknown_key", "command line", "resolution '" + cfg.resolution + "': this build has 64x64 (224x224 with -DPARALLAX_VS_ALL_SIZES=1)");
}

std::vector<Setup> setups_of(const StudyConfig& cfg, const std::vector<Dataset>& data)
{
    std::vector<Setup> out;
    auto add = [&](const std::string& net, const Dataset& d, const std::string& variant, vision::ViewSynthesisTrainOptions o) {
        o.epochs = cfg.epochs, o.warmup_epochs = cfg.warmup_epochs;
        char key[160];
        std::snprintf(key, sizeof key, "%s_%s_%s_%s_%s_%zux%zu_e%zu_s%llu%s", net.c_str(), cfg.preset.c_str(), cfg.resolution.c_str(),
                      d.name.c_str(), variant.c_str(), d.n_train, d.n_test, cfg.epochs, (unsigned long long)cfg.seed,
                      cfg.eval_train_mode ? "_evaltrain" : "");
        out.push_back({net, d.path, variant, o, key});
    };
    const auto& base = cfg.train;
    if (cfg.study == "architectures" || cfg.study == "depth") {
        for (std::size_t i = 0; i < (cfg.study == "depth" ? 1 : data.size()); ++i)
            for (const auto& n : cfg.nets) add(n, data[i], "default", base);
    } else if (cfg.study == "augmentation") {
        // "All techniques" has grafting on (the thesis's KITTI regime); each other row removes one.
        auto all = base;
        all.graft.enabled = true;
        auto no_color = all, no_flip = all, l2r = all, no_graft = all;
        no_color.augment.jitter = 0, no_flip.augment.flip = 0, l2r.bidirectional = false, no_graft.graft.enabled = false;
        add(cfg.net, data[0], "all", all), add(cfg.net, data[0], "no_color", no_color), add(cfg.net, data[0], "no_flip", no_flip);
        add(cfg.net, data[0], "left_to_right", l2r);
        add(cfg.net, data[0], no_graft.graft.enabled == base.graft.enabled ? "default" : "no_graft", no_graft);  // shares the architectures run
    } else if (cfg.study == "loss") {
        for (const char* k : {"smooth_l1", "l1", "l2"}) {
            auto o = base;
            o.loss.kind = k;
            add(cfg.net, data[0], o.loss.kind == base.loss.kind ? "default" : k, o);
        }
    } else {
        throw io::Error("unknown_key", "command line", "study '" + cfg.study + "': architectures, augmentation, loss or depth");
    }
    return out;
}

std::string machine()
{
    std::ifstream in("/proc/cpuinfo");
    for (std::string line; std::getline(in, line);)
        if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
    return "unknown CPU";
}

// The markdown table of a study.
std::string report_md(const StudyConfig& cfg, const io::Json& rep)
{
    std::string md = "# View synthesis: " + cfg.study + " study\n\n" + rep["scale"].get<std::string>() + "\n\n";
    char line[512];
    const bool depth = cfg.study == "depth";
    for (const auto& ds : rep["datasets"]) {
        std::snprintf(line, sizeof line, "## %s (baseline %.2f m, %zu train / %zu test pairs, median training disparity %.2f px)\n\n",
                      ds["name"].get<std::string>().c_str(), ds["baseline_m"].get<double>(), ds["pairs"][0].get<std::size_t>(),
                      ds["pairs"][1].get<std::size_t>(), ds["median_disparity_px"].get<double>());
        md += line;
        md += depth ? "| row | Abs Rel | Sq Rel | RMSE | RMSE log | d<1.25 | d<1.25^2 | d<1.25^3 | thesis (KITTI Eigen, 60 ep): Abs Rel / RMSE / d<1.25 |\n|---|---|---|---|---|---|---|---|---|\n"
                    : "| row | LPIPS | SSIM | PSNR (dB) | thesis LPIPS / SSIM / PSNR | train s |\n|---|---|---|---|---|---|\n";
        for (const auto& r : ds["rows"]) {
            std::string name = r.value("row", r.value("net", std::string()) + (r.value("variant", "default") == "default" ? "" : " (" + r["variant"].get<std::string>() + ")"));
            if (r.contains("finished") && !r["finished"].get<bool>()) {
                md += "| " + name + " | not finished: re-run the same command to continue |\n";
                continue;
            }
            std::string thesis = r.contains("thesis") ? r["thesis"].get<std::string>() : "";
            if (depth) {
                if (!r.contains("depth")) continue;
                const auto& e = r["depth"];
                std::snprintf(line, sizeof line, "| %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %s |\n", name.c_str(), e["abs_rel"].get<double>(),
                              e["sq_rel"].get<double>(), e["rmse"].get<double>(), e["rmse_log"].get<double>(), e["a1"].get<double>(),
                              e["a2"].get<double>(), e["a3"].get<double>(), thesis.c_str());
            } else {
                const auto& t = r["test"];
                const std::string secs = r.contains("timing") ? std::to_string(int(r["timing"]["train_seconds"].get<double>())) : "";
                std::snprintf(line, sizeof line, "| %s | not computed | %.3f | %.2f | %s | %s |\n", name.c_str(), t["ssim"].get<double>(),
                              t["psnr"].get<double>(), thesis.c_str(), secs.c_str());
                if (r.contains("test_left_to_right")) {  // the same net, every pair predicted left -> right
                    md += line;
                    const auto& l = r["test_left_to_right"];
                    std::snprintf(line, sizeof line, "| %s, scored left -> right only | not computed | %.3f | %.2f | | |\n", name.c_str(),
                                  l["ssim"].get<double>(), l["psnr"].get<double>());
                }
            }
            md += line;
        }
        md += "\n";
    }
    if (depth) {
        const auto& k = rep["kitti"];
        md += "## KITTI (Table II proper: real pairs, Eigen crop)\n\n";
        if (k["status"] == "measured") {
            const auto& e = k["real_right"];
            std::snprintf(line, sizeof line,
                          "| row | Abs Rel | Sq Rel | RMSE | RMSE log | d<1.25 | d<1.25^2 | d<1.25^3 | thesis: Abs Rel / RMSE / d<1.25 |\n"
                          "|---|---|---|---|---|---|---|---|---|\n"
                          "| real right view, %zu frames of split '%s', %d disparities | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %s |\n\n",
                          k["frames"].get<std::size_t>(), k["split"].get<std::string>().c_str(), k["num_disparities"].get<int>(),
                          e["abs_rel"].get<double>(), e["sq_rel"].get<double>(), e["rmse"].get<double>(), e["rmse_log"].get<double>(),
                          e["a1"].get<double>(), e["a2"].get<double>(), e["a3"].get<double>(), k["thesis"].get<std::string>().c_str());
            md += line;
            md += "The nets above are 64x64 nets trained on rendered pairs and get no KITTI row; a net trained at the Eigen size is scored "
                  "by `eval_depth --kitti DIR --checkpoint FILE`.\n\n";
        } else {
            md += "Needs KITTI: `--kitti=DIR` (a KITTI raw root holding the split's drives; `--kitti_split`, `--kitti_limit`) adds the "
                  "real-pair row on the Eigen split (the thesis: 0.136 / 5.954 / 0.857). Its net rows need nets trained on KITTI at the "
                  "Eigen size: `eval_depth --kitti DIR --checkpoint FILE`.\n\n";
        }
    }
    md += rep["notes"].get<std::string>() + "\n";
    // The curves as a figure and, for the reader who wants the numbers, as a list.
    md += "\n## Training curves (mean training loss per epoch; test PSNR on the first " + std::to_string(cfg.curve_images) + " test pairs)\n\n";
    md += "![Mean training loss against epoch, one line per setup](figures/" + cfg.study + "_loss.png)\n\n";
    for (const auto& ds : rep["datasets"])
        for (const auto& r : ds["rows"]) {
            if (!r.contains("curve")) continue;
            md += "- " + r["net"].get<std::string>() + " / " + ds["name"].get<std::string>() + " / " + r["variant"].get<std::string>() + ":";
            for (const auto& p : r["curve"]) {
                std::snprintf(line, sizeof line, " e%zu %.4f (%.2f dB);", p["epoch"].get<std::size_t>(), p["train_loss"].get<double>(), p["test_psnr"].get<double>());
                md += line;
            }
            md += " figure `" + r["figure"].get<std::string>() + "` (input | prediction | truth | error x4)\n";
        }
    return md;
}

std::string thesis_text(const StudyConfig& cfg, const Setup& s, double baseline, bool indoor)
{
    char b[96] = "";
    if (cfg.study == "architectures" && !indoor)
        for (const auto& r : table3)
            if (s.net == r.key) {
                const int i = baseline > 0.75 ? 1 : 0;
                std::snprintf(b, sizeof b, "%.3f / %.3f / %.1f", r.v[i][0], r.v[i][1], r.v[i][2]);
            }
    if (cfg.study == "augmentation")
        for (const auto& r : table6)
            if (s.variant == r.key || (s.variant == "default" && std::string(r.key) == "no_graft"))
                std::snprintf(b, sizeof b, "%.3f / %.3f / %.1f (LDI split)", r.v[0][0], r.v[0][1], r.v[0][2]);
    if (cfg.study == "depth")
        for (const auto& r : table2)
            if (s.net == r.key) std::snprintf(b, sizeof b, "%.3f / %.3f / %.3f", r.v[0], r.v[2], r.v[4]);
    if (cfg.study == "loss") std::snprintf(b, sizeof b, "not in the thesis text we have");
    return b;
}

// Table II proper, on KITTI: SGM on the real pairs of the split (Eigen crop, 1e-3 to 80 m, no median
// scaling; the same library calls as eval_depth), the thesis's reference row. The nets of this study are
// 64x64 nets trained on rendered pairs, so they get no KITTI row: a net trained at the Eigen size is
// scored by eval_depth --checkpoint.
io::Json kitti_section(const StudyConfig& cfg, ThreadPool* pool)
{
    if (cfg.kitti.empty()) return {{"status", "needs KITTI"}};
    const vision::KittiRaw kitti(cfg.kitti, cfg.kitti_split == "eigen" ? vision::eigen_test_split() : vision::read_split_file(cfg.kitti_split));
    const std::size_t n = cfg.kitti_limit ? std::min(cfg.kitti_limit, kitti.size()) : kitti.size();
    vision::StereoDepthOptions o;
    o.sgm.num_disparities = cfg.kitti_disparities;
    vision::StereoDepth sd(o);
    const vision::DepthEvalOptions eval;
    vision::DepthErrorMean mean;
    for (std::size_t i = 0; i < n; ++i) {
        const auto s = kitti.load(i);
        const auto z = sd.depth(s.left.view(), s.right.view(), s.fx, s.baseline, s.depth.width(), s.depth.height(), pool);
        mean.add(vision::depth_errors(s.depth.view(), z.view(), eval));
    }
    return {{"status", "measured"}, {"root", cfg.kitti}, {"split", cfg.kitti_split}, {"frames", n}, {"num_disparities", cfg.kitti_disparities},
            {"real_right", to_json(mean.mean())}, {"thesis", "0.136 / 5.954 / 0.857"}};
}

// world: mpirun's ranks, or null for one process.
int study(int argc, char** argv, [[maybe_unused]] const cli::World* world)
{
    const auto session_start = Clock::now();
    StudyConfig cfg;  // (cli.hpp: --help, --quiet; a '-' in a key reads as '_', so --time-budget works)
    cli::parse(cfg, argc, argv,
               {"reproduce_view_synthesis",
                "the thesis's view-synthesis tables (architectures: Table III; augmentation: Table VI; loss: Table VII; depth: Table II's "
                "protocol) with copy / median-shift / true-warp reference rows; resumable; writes <out>/<study>.{md,json} and figures",
                "reproduce_view_synthesis --study=architectures --data=/tmp/stereo64 --pairs=[1000,200] --epochs=4 --time-budget=3600\n"
                "mpirun -np 4 reproduce_view_synthesis --study=architectures --data=/tmp/stereo64 --threads=1   # a rank per setup"});
    if (cfg.pairs.size() != 2) throw io::Error("format", "command line", "--pairs is [train, test], e.g. --pairs=[5000,1000]");
    ThreadPool pool(cfg.threads ? cfg.threads : default_thread_count());

    std::vector<std::string> paths;
    for (const auto& e : fs::directory_iterator(cfg.data))
        if (e.is_directory() && e.path().filename().string().rfind("baseline_", 0) == 0) paths.push_back(e.path().string());
    std::sort(paths.begin(), paths.end());
    if (paths.empty()) throw io::Error("missing", cfg.data, "no baseline_* dataset folder (make one with make_stereo_dataset --out=" + cfg.data + ")");
    if (cfg.study != "architectures") paths.resize(1);
    if (!cfg.indoor.empty() && cfg.study == "architectures") paths.push_back(cfg.indoor);
    std::vector<Dataset> data;
    for (const auto& p : paths) data.push_back(open_dataset(p, cfg));
    const auto setups = setups_of(cfg, data);

    // This process's setups (every one alone; rank r of N: setups r, r + N, ...), in order; after one
    // is stopped by the time budget the rest wait for the next session.
    int rank = 0, ranks = 1;
#if PARALLAX_EXAMPLES_MPI
    if (world) rank = world->rank(), ranks = world->size();
#endif
    // The KITTI row needs no net: scored before any training, so a wrong --kitti or --kitti_split fails
    // at once instead of after hours of it (rank 0 writes the report).
    const io::Json kitti = cfg.study == "depth" && rank == 0 ? kitti_section(cfg, &pool) : io::Json();
    std::map<std::string, io::Json> trained;  // setup key -> its row (null: not finished)
    bool mine_finished = true;
    for (std::size_t i = 0; i < setups.size(); ++i) {
        if (int(i % std::size_t(ranks)) != rank) continue;
        const Setup& s = setups[i];
        const Dataset& d = *std::find_if(data.begin(), data.end(), [&](const Dataset& x) { return x.path == s.dataset; });
        std::printf("%s: %s on %s\n", cfg.study.c_str(), s.net.c_str(), d.name.c_str());
        io::Json row = mine_finished ? runner(s.net, cfg)(cfg, s, d, pool, session_start) : finished_row(cfg, s);
        if (row.is_null()) mine_finished = false;
        trained[s.key] = row;
    }
#if PARALLAX_EXAMPLES_MPI
    if (world && ranks > 1) {  // rank 0 gathers every rank's rows; the others are done
        const auto all = world->gather(io::Json(trained).dump());
        if (rank != 0) return mine_finished ? 0 : 3;
        for (const auto& text : all) {
            const io::Json rows = io::parse_json(text, "a rank's results");  // named: items() of a temporary would dangle in the loop
            for (const auto& [key, row] : rows.items()) trained[key] = row;
        }
    }
#endif

    io::Json rep = {{"program", "reproduce_view_synthesis"}, {"study", cfg.study}, {"datasets", io::Json::array()}};
    bool finished = true;
    for (const auto& d : data) {
        io::Json ds = {{"name", d.name}, {"path", d.path}, {"baseline_m", d.baseline}, {"pairs", {d.n_train, d.n_test}},
                       {"median_disparity_px", d.median_disparity}};
        io::Json rows = cfg.study == "depth" ? depth_reference_rows(cfg, d, &pool) : reference_rows(d);
        if (cfg.study == "depth")
            for (auto& r : rows)
                if (r["reference"] == "real_right") r["thesis"] = "0.136 / 5.954 / 0.857";
        for (const auto& s : setups) {
            if (s.dataset != d.path) continue;
            io::Json row = trained.at(s.key);
            if (row.is_null()) {
                finished = false;
                row = {{"net", s.net}, {"variant", s.variant}, {"finished", false}};
            }
            row["thesis"] = thesis_text(cfg, s, d.baseline, d.name.rfind("indoor", 0) == 0);
            rows.push_back(row);
        }
        ds["rows"] = rows;
        rep["datasets"].push_back(ds);
    }
    char scale[900];
    std::snprintf(scale, sizeof scale,
                  "Scale: %s preset at %s, %zu training / %zu test pairs per dataset, %zu epochs (%zu warm-up) of batch %zu, seed %llu. "
                  "The thesis: paper preset at 224x224, 20,000 / 4,000 pairs, 50 epochs (10 warm-up), batch 8 (Table III); the LDI split of "
                  "KITTI at 128x384, 150 epochs (Tables VI, VII); KITTI Eigen split, 60 epochs (Table II). Machine: %s, %zu threads.",
                  cfg.preset.c_str(), cfg.resolution.c_str(), data[0].n_train, data[0].n_test, cfg.epochs, cfg.warmup_epochs, cfg.train.batch,
                  (unsigned long long)cfg.seed, machine().c_str(), pool.size());
    rep["scale"] = scale;
    if (cfg.study == "depth") rep["kitti"] = kitti;
    std::vector<io::Series> curves;
    for (const auto& ds : rep["datasets"])
        for (const auto& r : ds["rows"])
            if (r.contains("curve")) {
                io::Series c{.label = r["net"].get<std::string>() + " / " + ds["name"].get<std::string>() + " / " + r["variant"].get<std::string>(),
                             .marker_size = 2};
                for (const auto& p : r["curve"]) c.x.push_back(p["epoch"].get<double>()), c.y.push_back(p["train_loss"].get<double>());
                curves.push_back(std::move(c));
            }
    fs::create_directories(fs::path(cfg.out) / "figures");
    write_curves(fs::path(cfg.out) / "figures" / (cfg.study + "_loss.png"), curves);
    rep["finished"] = finished;
    rep["notes"] = std::string(
        "LPIPS is not computed: it needs VGG16 and LPIPS weights that cannot be downloaded here (SPEC Decision 10). "
        "Every row is scored on the same test pairs with the same code (vision::psnr, vision::ssim: torchmetrics semantics, "
        "per image, averaged), even pairs left -> right and odd pairs right -> left, nets in inference mode (Decision 4). "
        "Reference rows: copy = the input view itself; median shift = the input moved by the training set's median disparity "
        "(over all pixels of the training left views, sky as 0 px), linear interpolation, borders clamped; true warp = for the right view, "
        "the left view splatted by the renderer's depth (nearer surface wins, holes filled from the farther neighbour on the row), for the "
        "left view, the right view sampled at x - d with the left depth (no holes; occluded pixels show their occluder).") +
        (cfg.study == "depth" ? " Depth: left view and a right view (real, reference or predicted left -> right) matched by two-way SGM (census, "
                                "num_disparities " + std::to_string(cfg.num_disparities) + ", holes filled from the background), depth = f B / d, "
                                "errors over pixels with 0.001 < depth < 80 m on the whole frame (no crop, no median scaling), means over images."
                              : "") +
        (cfg.study == "augmentation" ? " 'all' trains with flip, colour jitter, data grafting and both directions; 'left_to_right' keeps the "
                                       "direction token's layer but always feeds 0 (the thesis removed the layer), so on the odd test pairs (right -> left, "
                                       "token 1) it is asked for what it never learned: its row 'scored left -> right only' predicts every "
                                       "test pair left -> right, the one direction it knows (the thesis does not say how it scored that row); "
                                       "the thesis's rows are KITTI LDI split numbers for Swin (U-Net)." : "");
    fs::create_directories(cfg.out);
    io::write_file_atomic(fs::path(cfg.out) / (cfg.study + ".json"), rep.dump(1) + "\n");
    io::write_file_atomic(fs::path(cfg.out) / (cfg.study + ".md"), report_md(cfg, rep));
    std::printf("%s: %s/%s.md\n", finished ? "done" : "stopped (re-run the same command to continue)", cfg.out.c_str(), cfg.study.c_str());
    return finished ? 0 : 3;
}

int main(int argc, char** argv)
{
    return cli::run("reproduce_view_synthesis", argc, argv, [&](const cli::World* world) { return study(argc, argv, world); });
}
