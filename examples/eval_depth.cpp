// examples/eval_depth.cpp: Table II of the thesis. How much depth does a predicted stereo view hold?
//
// For every test image: take the left view, get a right view (the real one, or a view-synthesis
// net's prediction), match the two with semi-global matching in both directions, merge them
// (SPEC §3.2), turn disparity into depth with the calibrated focal length and baseline, and score it
// against the ground truth (Velodyne for KITTI, rendered depth for a parallax stereo folder) with the
// Eigen et al. errors: abs rel, sq rel, RMSE, RMSE log, delta < 1.25^k. The report is JSON and markdown.
//
//   eval_depth --kitti /data/kitti_raw --split eigen --json table2.json --md table2.md
//   eval_depth --stereo runs/sim_stereo --split test --num-disparities 32
//
// The "stereo matching on the real pair" row needs no network. --checkpoint adds a row for a trained
// net (--net swin_unet | swin_ed | cnn_unet | cnn_ed, paper presets at the thesis's Eigen size:
// 96x320 padded by 32 zeros each side to 96x384, direction 0); any function from the left RGB image to
// a predicted right image in [0, 1] can be a row (see `Predictor`).
#include "cli.hpp"

#include "parallax/io/atomic_file.hpp"
#include "parallax/io/checkpoint.hpp"
#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/nets/cnn_unet.hpp"
#include "parallax/nets/swin_encoder_decoder.hpp"
#include "parallax/nets/swin_unet.hpp"
#include "parallax/vision/depth_eval.hpp"
#include "parallax/vision/depth_metrics.hpp"
#include "parallax/vision/kitti_raw.hpp"
#include "parallax/vision/kitti_splits.hpp"
#include "parallax/vision/stereo_folder.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <functional>
#include <string>
#include <vector>

using namespace parallax;
using namespace parallax::vision;

namespace {

// One evaluation sample: the stereo pair, ground-truth depth of the left view, calibration.
struct Sample {
    Image<std::uint8_t> left, right;
    Image<float> depth;
    double fx, baseline;
};

// A view-synthesis model: left RGB8 in, predicted right view (H, W, 3) in [0, 1] out.
using Predictor = std::function<Image<float>(const Image<std::uint8_t>& left)>;

// A trained net as a predictor: resize the input to the net's width less the padding, pad with zeros
// (the thesis's transforms.Pad), predict the right view, crop the padding off.
template <class Net>
Predictor net_predictor(const std::string& checkpoint, std::size_t pad, ThreadPool& pool)
{
    constexpr std::size_t h = Net::in_shape::dim(0);
    const std::size_t inner = Net::in_shape::dim(1) - 2 * pad;
    auto net = std::make_shared<Net>();
    io::load_checkpoint(checkpoint, *net);
    auto cache = std::make_shared<typename Net::Cache>();
    return [net, cache, pad, inner, &pool](const Image<std::uint8_t>& left) {
        const Image<std::uint8_t> small = resize_u8(left.view(), inner, h);
        Tensor<typename Net::in_shape> x(1), y(1);
        for (std::size_t r = 0; r < h; ++r)
            for (std::size_t c = 0; c < inner; ++c)
                for (std::size_t k = 0; k < 3; ++k) x(0, r, c + pad, k) = float(small(r, c, k)) / 255.f;
        Context ctx{Mode::eval, &pool};
        net->forward(x, 0.f, y, *cache, ctx);
        Image<float> out(inner, h, 3);
        for (std::size_t r = 0; r < h; ++r)
            for (std::size_t c = 0; c < inner; ++c)
                for (std::size_t k = 0; k < 3; ++k) out(r, c, k) = y(0, r, c + pad, k);
        return out;
    };
}

struct Row {
    std::string method;
    DepthErrorMean mean;
};

// The options (on the command line a "-" in a key reads as "_": --num-disparities as the thesis scripts spelled it). Empty strings: not given.
struct EvalConfig {
    std::string kitti, stereo;      // exactly one: a KITTI raw root or a parallax stereo folder
    std::string split;              // KITTI: "eigen" (default) or a split file; stereo folder: "test" (default)
    std::size_t limit = 0;          // first N images only (0: all)
    int num_disparities = 64;
    std::size_t match_width = 0, match_height = 0;  // match at this size (0: the image's)
    std::string merge = "as_is";    // as_is | reprojected (the two-way merge, SPEC §3.2)
    std::string crop;               // eigen | garg | none (default: eigen for KITTI, none otherwise)
    std::string checkpoint, net = "swin_unet";  // a trained view-synthesis net as a second row
    std::string json, md;           // report files
    std::size_t threads = 0;        // 0: every core
    template <class V>
    void fields(V& v)
    {
        v("kitti", kitti), v("stereo", stereo), v("split", split), v("limit", limit), v("num_disparities", num_disparities);
        v("match_width", match_width), v("match_height", match_height), v("merge", merge), v("crop", crop);
        v("checkpoint", checkpoint), v("net", net), v("json", json), v("md", md), v("threads", threads);
    }
};

}  // namespace

int main(int argc, char** argv)
{
    EvalConfig cfg;
    cli::parse(cfg, argc, argv,
               {"eval_depth",
                "Table II of the thesis: depth from stereo matching (SGM, both directions merged) on the real pair and,\n"
                "with --checkpoint, on a view-synthesis net's predicted right view, scored against ground truth\n"
                "(Velodyne for KITTI, rendered depth for a stereo folder) with the Eigen et al. errors.",
                "eval_depth --kitti /data/kitti_raw --split eigen --json table2.json --md table2.md\n"
                "eval_depth --stereo runs/sim_stereo --split test --num-disparities 32"});
    if (cfg.kitti.empty() == cfg.stereo.empty()) {
        std::fprintf(stderr, "eval_depth: give exactly one of --kitti ROOT and --stereo ROOT (eval_depth --help lists the options)\n");
        return 2;
    }
    try {
        std::size_t count = 0;
        std::function<Sample(std::size_t)> load;
        std::unique_ptr<KittiRaw> kitti;
        std::unique_ptr<StereoFolder> folder;
        std::vector<std::size_t> ids;
        if (!cfg.kitti.empty()) {
            const std::string split = cfg.split.empty() ? "eigen" : cfg.split;
            kitti = std::make_unique<KittiRaw>(cfg.kitti, split == "eigen" ? eigen_test_split() : read_split_file(split));
            count = kitti->size();
            load = [&](std::size_t i) {
                auto s = kitti->load(i);
                return Sample{std::move(s.left), std::move(s.right), std::move(s.depth), s.fx, s.baseline};
            };
        } else {
            folder = std::make_unique<StereoFolder>(cfg.stereo);
            ids = folder->indices(cfg.split.empty() ? "test" : cfg.split);
            count = ids.size();
            load = [&](std::size_t i) {
                auto s = folder->load(ids[i]);
                return Sample{std::move(s.left), std::move(s.right), std::move(s.depth), folder->fx(), s.info.baseline};
            };
        }
        if (cfg.limit && cfg.limit < count) count = cfg.limit;

        StereoDepthOptions opt;
        opt.sgm.num_disparities = cfg.num_disparities;
        opt.match_width = cfg.match_width;
        opt.match_height = cfg.match_height;
        if (cfg.merge != "as_is" && cfg.merge != "reprojected") {
            std::fprintf(stderr, "eval_depth: --merge must be as_is or reprojected, not '%s'\n", cfg.merge.c_str());
            return 2;
        }
        opt.merge = cfg.merge == "reprojected" ? TwoWayMerge::reprojected : TwoWayMerge::as_is;
        StereoDepth stereo(opt);
        // The Eigen crop is KITTI's; rendered stereo folders are scored on the whole frame.
        if (cfg.crop.empty()) cfg.crop = !cfg.kitti.empty() ? "eigen" : "none";
        DepthEvalOptions eval;
        eval.crop = cfg.crop == "eigen" ? DepthCrop::eigen : cfg.crop == "garg" ? DepthCrop::garg : DepthCrop::none;
        ThreadPool pool(cfg.threads ? cfg.threads : default_thread_count());

        // Predictors by row name; the real right view is the reference row of Table II.
        std::vector<std::pair<Row, Predictor>> rows;
        rows.push_back({{"Stereo matching on the real pair", {}}, nullptr});
        if (!cfg.checkpoint.empty()) {
            using Kitti = Shape<96, 384, 3>;
            const std::string& net = cfg.net;
            Predictor p = net == "swin_unet" ? net_predictor<SwinUNetPaper<Kitti>>(cfg.checkpoint, 32, pool)
                        : net == "swin_ed"   ? net_predictor<SwinEncoderDecoderPaper<Kitti>>(cfg.checkpoint, 32, pool)
                        : net == "cnn_unet"  ? net_predictor<CnnUNetPaper<Kitti>>(cfg.checkpoint, 32, pool)
                        : net == "cnn_ed"    ? net_predictor<CnnEncoderDecoderPaper<Kitti>>(cfg.checkpoint, 32, pool)
                                             : Predictor{};
            if (!p) {
                std::fprintf(stderr, "eval_depth: --net must be swin_unet, swin_ed, cnn_unet or cnn_ed\n");
                return 2;
            }
            rows.push_back({{net + " (" + cfg.checkpoint + ")", {}}, p});
        }
        for (std::size_t i = 0; i < count; ++i) {
            const Sample s = load(i);
            for (auto& [row, predict] : rows) {
                if (!predict) {
                    const auto z = stereo.depth(s.left.view(), s.right.view(), s.fx, s.baseline, s.depth.width(), s.depth.height(), &pool);
                    row.mean.add(depth_errors(s.depth.view(), z.view(), eval));
                    continue;
                }
                // A net predicts at its own size: the input is brought to it (the focal length with it),
                // and the prediction quantised as the thesis does ((x * 255).astype(uint8)).
                const Image<std::uint8_t> right = to_u8(predict(s.left).view());
                const Image<std::uint8_t> left = resize_u8(s.left.view(), right.width(), right.height());
                const double fx = s.fx * double(right.width()) / double(s.left.width());
                const auto z = stereo.depth(left.view(), right.view(), fx, s.baseline, s.depth.width(), s.depth.height(), &pool);
                row.mean.add(depth_errors(s.depth.view(), z.view(), eval));
            }
            if ((i + 1) % 50 == 0) std::fprintf(stderr, "%zu / %zu\n", i + 1, count);
        }

        io::Json report = {{"table", "II"}, {"images", count}, {"num_disparities", opt.sgm.num_disparities},
                                 {"merge", cfg.merge}, {"crop", cfg.crop}, {"max_depth", 80}, {"median_scaling", false},
                                 {"rows", io::Json::array()}};
        std::string md = "| Method | Abs Rel | Sq Rel | RMSE | RMSE log | d<1.25 | d<1.25^2 | d<1.25^3 | images |\n|---|---|---|---|---|---|---|---|---|\n";
        for (const auto& [row, predict] : rows) {
            const auto m = row.mean.mean();
            report["rows"].push_back({{"method", row.method}, {"abs_rel", m.abs_rel}, {"sq_rel", m.sq_rel}, {"rmse", m.rmse}, {"rmse_log", m.rmse_log},
                                      {"a1", m.a1}, {"a2", m.a2}, {"a3", m.a3}, {"images", row.mean.images()}});
            char line[256];
            std::snprintf(line, sizeof line, "| %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %zu |\n", row.method.c_str(), m.abs_rel, m.sq_rel,
                          m.rmse, m.rmse_log, m.a1, m.a2, m.a3, row.mean.images());
            md += line;
        }
        std::printf("%s", md.c_str());
        if (!cfg.json.empty()) {
            io::AtomicFile f(cfg.json);
            f.stream() << report.dump(2) << "\n";
            f.commit();
        }
        if (!cfg.md.empty()) {
            io::AtomicFile f(cfg.md);
            f.stream() << md;
            f.commit();
        }
    } catch (const parallax::Error& e) {
        std::fprintf(stderr, "eval_depth: %s\n", e.what());
        return 1;
    }
    return 0;
}
