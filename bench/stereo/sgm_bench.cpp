// bench/stereo/sgm_bench.cpp: parallax::vision::StereoSgm against OpenCV's StereoSGBM on synthetic
// textured pairs with exact ground-truth disparity, at 224x224 and 375x1242, 64 disparities, and on
// rendered pairs of a parallax stereo folder (examples/make_stereo_dataset) when one is given.
//
// Prints bad-pixel rates (> 1 px, > 3 px; unmatched pixels count as bad, columns < 64 skipped, as
// both matchers leave them empty), density, and the median time of several runs with the same
// thread count for both. OpenCV is compiled in when its headers are on the include path: build with
// bench/stereo/run.sh (adds pkg-config opencv4); the CMake target alone times parallax only.
//   bench/stereo/run.sh [threads] [stereo_folder]     # or: build/bench/sgm_bench [threads] [stereo_folder]
#include "bench.hpp"

#include "parallax/vision/disparity_metrics.hpp"
#include "parallax/vision/color.hpp"
#include "parallax/vision/sgm.hpp"
#include "parallax/vision/stereo_folder.hpp"
#include "parallax/vision/synthetic_stereo.hpp"

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#if __has_include(<opencv2/calib3d.hpp>)
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#define SGM_BENCH_OPENCV 1
#endif

using namespace parallax;
using namespace parallax::vision;

namespace {

#if defined(SGM_BENCH_OPENCV)
cv::Ptr<cv::StereoSGBM> opencv_matcher(int nd, int mode, bool thesis)
{
    if (thesis)  // SPEC §3.2: the thesis code's parameters (P1 = 8*3*3^2, P2 = 32*3*3^2, ...)
        return cv::StereoSGBM::create(0, nd, 3, 216, 864, 1, 1, 1, 1, 1, cv::StereoSGBM::MODE_SGBM_3WAY);
    // OpenCV's documented recommendation for one channel: P1 = 8 bs^2, P2 = 32 bs^2.
    return cv::StereoSGBM::create(0, nd, 3, 72, 288, 1, 63, 10, 50, 1, mode);
}
void opencv_disparity(cv::StereoSGBM& m, const SyntheticStereo& p, Image<float>& out)
{
    const int w = int(p.left.width()), h = int(p.left.height());
    const cv::Mat l(h, w, CV_8UC1, const_cast<std::uint8_t*>(p.left.data())), r(h, w, CV_8UC1, const_cast<std::uint8_t*>(p.right.data()));
    cv::Mat d;
    m.compute(l, r, d);
    if (out.width() != std::size_t(w) || out.height() != std::size_t(h)) out = Image<float>(std::size_t(w), std::size_t(h), 1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const short v = d.at<short>(y, x);
            out(std::size_t(y), std::size_t(x)) = v < 0 ? invalid_disparity : float(v) / 16.f;
        }
}
#endif

}  // namespace

int main(int argc, char** argv)
{
    const std::size_t threads = argc > 1 ? std::size_t(std::atoi(argv[1])) : default_thread_count();
    bench::print_machine("StereoSgm vs OpenCV StereoSGBM (synthetic pairs with exact disparity)");
    std::printf("# threads: %zu for both\n", threads);
    ThreadPool pool(threads);
#if defined(SGM_BENCH_OPENCV)
    cv::setNumThreads(int(threads));
    std::printf("# OpenCV %s\n", CV_VERSION);
#else
    std::printf("# OpenCV baseline not compiled in (headers not found): build with bench/stereo/run.sh\n");
#endif
    const int nd = 64;
    const int runs = 7;
    struct Size {
        std::size_t w, h;
    };
    std::vector<std::pair<std::string, std::vector<SyntheticStereo>>> sets;
    for (const Size s : {Size{224, 224}, Size{1242, 375}}) {
        Rng rng(2023);
        char title[128];
        std::snprintf(title, sizeof title, "synthetic %zux%zu", s.h, s.w);
        sets.push_back({title, {make_synthetic_stereo(s.w, s.h, 0.9f * float(nd), rng)}});
    }
    if (argc > 2) {
        // Rendered pairs: ground-truth disparity fx B / depth of the left view; no depth = unknown.
        StereoFolder folder(argv[2]);
        std::vector<SyntheticStereo> pairs;
        for (std::size_t i : folder.indices("test")) {
            if (pairs.size() == 10) break;
            auto smp = folder.load(i);
            SyntheticStereo p{rgb_to_grey(smp.left.view()), rgb_to_grey(smp.right.view()), Image<float>(folder.width(), folder.height(), 1)};
            for (std::size_t k = 0; k < p.disparity.size(); ++k) {
                const float z = smp.depth.data()[k];
                p.disparity.data()[k] = z > 0 ? float(folder.fx() * smp.info.baseline / z) : -1.f;
            }
            pairs.push_back(std::move(p));
        }
        sets.push_back({"rendered pairs of " + std::string(argv[2]), std::move(pairs)});
    }
    for (const auto& [title, pairs] : sets) {
        if (pairs.empty()) continue;
        std::printf("\n%s: %zu pair(s) of %zux%zu, %d disparities, %d runs (median time per pair)\n", title.c_str(), pairs.size(),
                    pairs[0].left.height(), pairs[0].left.width(), nd, runs);
        const SyntheticStereo& pair = pairs[0];

        // The vector kernels must reproduce the scalar reference before anything is timed.
        {
            SgmOptions fast, ref;
            fast.num_disparities = ref.num_disparities = nd;
            ref.reference_kernels = true;
            const auto a = StereoSgm(fast).match(pair.left.view(), pair.right.view(), &pool);
            const auto b = StereoSgm(ref).match(pair.left.view(), pair.right.view(), &pool);
            if (a.pixels() != b.pixels()) {
                std::printf("FAIL: SIMD and scalar SGM disagree\n");
                return 1;
            }
            std::printf("  check: SIMD kernels == scalar reference (%s)\n", vision::detail::sgm_has_simd ? bench::simd().c_str() : "no SIMD");
        }
        // Accuracy pooled over all pairs of the set, time on the first.
        auto score = [&](const char* name, const std::function<void(const SyntheticStereo&, Image<float>&)>& run, double base) {
            Image<float> d;
            const double t = bench::median_seconds(runs, [&] { run(pair, d); });
            BadPixelRates sum;
            for (const auto& p : pairs) {
                run(p, d);
                const auto r = bad_pixel_rates(p.disparity.view(), d.view(), std::size_t(nd));
                sum.bad1 += r.bad1 * double(r.pixels), sum.bad3 += r.bad3 * double(r.pixels), sum.density += r.density * double(r.pixels);
                sum.mean_abs_error += r.mean_abs_error * r.density * double(r.pixels);
                sum.pixels += r.pixels;
            }
            const double n = double(sum.pixels);
            std::printf("  %-34s bad>1 %6.2f%%  bad>3 %6.2f%%  density %6.2f%%  mae %.3f px  %8.2f ms", name, 100 * sum.bad1 / n, 100 * sum.bad3 / n,
                        100 * sum.density / n, sum.density > 0 ? sum.mean_abs_error / sum.density : 0.0, 1e3 * t);
            if (base > 0) std::printf("  (%.2fx OpenCV HH time)", t / base);
            std::printf("\n");
            return t;
        };

        double base = 0;
#if defined(SGM_BENCH_OPENCV)
        {
            auto hh = opencv_matcher(nd, cv::StereoSGBM::MODE_HH, false);
            base = score("OpenCV SGBM MODE_HH (8 paths)", [&](const SyntheticStereo& p, Image<float>& d) { opencv_disparity(*hh, p, d); }, 0);
            auto w3 = opencv_matcher(nd, cv::StereoSGBM::MODE_SGBM_3WAY, false);
            score("OpenCV SGBM MODE_SGBM_3WAY", [&](const SyntheticStereo& p, Image<float>& d) { opencv_disparity(*w3, p, d); }, base);
            auto th = opencv_matcher(nd, 0, true);
            score("OpenCV SGBM thesis params (3WAY)", [&](const SyntheticStereo& p, Image<float>& d) { opencv_disparity(*th, p, d); }, base);
        }
#endif
        struct Ours {
            const char* name;
            SgmCost cost;
            SgmPaths paths;
            bool reference;
        };
        for (const Ours o : {Ours{"parallax census, 8 paths", SgmCost::census, SgmPaths::eight, false},
                             Ours{"parallax census, 4 paths", SgmCost::census, SgmPaths::four, false},
                             Ours{"parallax census, 3-way", SgmCost::census, SgmPaths::three_way, false},
                             Ours{"parallax BT 3x3, 8 paths", SgmCost::birchfield_tomasi, SgmPaths::eight, false},
                             Ours{"parallax census, 8 paths, scalar", SgmCost::census, SgmPaths::eight, true}}) {
            SgmOptions opt;
            opt.num_disparities = nd;
            opt.cost = o.cost;
            opt.paths = o.paths;
            opt.reference_kernels = o.reference;
            StereoSgm sgm(opt);
            score(o.name, [&](const SyntheticStereo& p, Image<float>& d) { sgm.match(p.left.view(), p.right.view(), d, &pool); }, base);
        }
    }
    return 0;
}
