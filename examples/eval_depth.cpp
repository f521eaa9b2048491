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
#include <map>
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

std::map<std::string, std::string> parse(int argc, char** argv)
{
    std::map<std::string, std::string> a{{"split", ""}, {"limit", "0"}, {"num-disparities", "64"}, {"merge", "as_is"},
                                         {"match-width", "0"}, {"match-height", "0"}, {"threads", "0"}, {"crop", ""}};
    for (int i = 1; i + 1 < argc; i += 2) a[std::string(argv[i]).substr(2)] = argv[i + 1];
    return a;
}

}  // namespace

int main(int argc, char** argv)
{
    auto args = parse(argc, argv);
    if (!args.count("kitti") && !args.count("stereo")) {
        std::fprintf(stderr, "usage: eval_depth (--kitti ROOT [--split eigen|FILE] | --stereo ROOT [--split test]) [--limit N]\n"
                             "       [--num-disparities 64] [--match-width W --match-height H] [--merge as_is|reprojected]\n"
                             "       [--crop eigen|garg|none] [--checkpoint FILE [--net swin_unet|swin_ed|cnn_unet|cnn_ed]] [--json OUT] [--md OUT] [--threads N]\n");
        return 2;
    }
    try {
        std::size_t count = 0;
        std::function<Sample(std::size_t)> load;
        std::unique_ptr<KittiRaw> kitti;
        std::unique_ptr<StereoFolder> folder;
        std::vector<std::size_t> ids;
        if (args.count("kitti")) {
            const std::string split = args["split"].empty() ? "eigen" : args["split"];
            kitti = std::make_unique<KittiRaw>(args["kitti"], split == "eigen" ? eigen_test_split() : read_split_file(split));
            count = kitti->size();
            load = [&](std::size_t i) {
                auto s = kitti->load(i);
                return Sample{std::move(s.left), std::move(s.right), std::move(s.depth), s.fx, s.baseline};
            };
        } else {
            folder = std::make_unique<StereoFolder>(args["stereo"]);
            ids = folder->indices(args["split"].empty() ? "test" : args["split"]);
            count = ids.size();
            load = [&](std::size_t i) {
                auto s = folder->load(ids[i]);
                return Sample{std::move(s.left), std::move(s.right), std::move(s.depth), folder->fx(), s.info.baseline};
            };
        }
        if (const std::size_t limit = std::stoul(args["limit"]); limit && limit < count) count = limit;

        StereoDepthOptions opt;
        opt.sgm.num_disparities = std::stoi(args["num-disparities"]);
        opt.match_width = std::stoul(args["match-width"]);
        opt.match_height = std::stoul(args["match-height"]);
        opt.merge = args["merge"] == "reprojected" ? TwoWayMerge::reprojected : TwoWayMerge::as_is;
        StereoDepth stereo(opt);
        // The Eigen crop is KITTI's; rendered stereo folders are scored on the whole frame.
        if (args["crop"].empty()) args["crop"] = args.count("kitti") ? "eigen" : "none";
        DepthEvalOptions eval;
        eval.crop = args["crop"] == "eigen" ? DepthCrop::eigen : args["crop"] == "garg" ? DepthCrop::garg : DepthCrop::none;
        const std::size_t threads = std::stoul(args["threads"]);
        ThreadPool pool(threads ? threads : default_thread_count());

        // Predictors by row name; the real right view is the reference row of Table II.
        std::vector<std::pair<Row, Predictor>> rows;
        rows.push_back({{"Stereo matching on the real pair", {}}, nullptr});
        if (args.count("checkpoint")) {
            using Kitti = Shape<96, 384, 3>;
            const std::string net = args.count("net") ? args["net"] : "swin_unet";
            Predictor p = net == "swin_unet" ? net_predictor<SwinUNetPaper<Kitti>>(args["checkpoint"], 32, pool)
                        : net == "swin_ed"   ? net_predictor<SwinEncoderDecoderPaper<Kitti>>(args["checkpoint"], 32, pool)
                        : net == "cnn_unet"  ? net_predictor<CnnUNetPaper<Kitti>>(args["checkpoint"], 32, pool)
                        : net == "cnn_ed"    ? net_predictor<CnnEncoderDecoderPaper<Kitti>>(args["checkpoint"], 32, pool)
                                             : Predictor{};
            if (!p) {
                std::fprintf(stderr, "eval_depth: --net must be swin_unet, swin_ed, cnn_unet or cnn_ed\n");
                return 2;
            }
            rows.push_back({{net + " (" + args["checkpoint"] + ")", {}}, p});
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

        nlohmann::json report = {{"table", "II"}, {"images", count}, {"num_disparities", opt.sgm.num_disparities},
                                 {"merge", args["merge"]}, {"crop", args["crop"]}, {"max_depth", 80}, {"median_scaling", false},
                                 {"rows", nlohmann::json::array()}};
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
        if (args.count("json")) {
            io::AtomicFile f(args["json"]);
            f.stream() << report.dump(2) << "\n";
            f.commit();
        }
        if (args.count("md")) {
            io::AtomicFile f(args["md"]);
            f.stream() << md;
            f.commit();
        }
    } catch (const parallax::Error& e) {
        std::fprintf(stderr, "eval_depth: %s\n", e.what());
        return 1;
    }
    return 0;
}
