// bench/stereo/sgm_bench.cpp: parallax::vision::StereoSgm against OpenCV's StereoSGBM on synthetic
// textured pairs with exact ground-truth disparity, at 224x224 and 375x1242, 64 disparities.
//
// Prints bad-pixel rates (> 1 px, > 3 px; unmatched pixels count as bad, columns < 64 skipped, as
// both matchers leave them empty), density, and the median time of several runs with the same
// thread count for both. OpenCV is compiled in when its headers are on the include path: build with
// bench/stereo/run.sh (adds pkg-config opencv4); the CMake target alone times parallax only.
//   bench/stereo/run.sh            # or: build/bench/sgm_bench [threads]
#include "bench.hpp"

#include "parallax/vision/disparity_metrics.hpp"
#include "parallax/vision/sgm.hpp"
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

struct Method {
    std::string name;
    std::function<void(const SyntheticStereo&, Image<float>&)> run;
};

void report(const char* name, const SyntheticStereo& p, const Image<float>& d, double seconds, double base_seconds, int nd)
{
    const auto r = bad_pixel_rates(p.disparity.view(), d.view(), std::size_t(nd));
    std::printf("  %-34s bad>1 %6.2f%%  bad>3 %6.2f%%  density %6.2f%%  mae %.3f px  %8.2f ms", name, 100 * r.bad1, 100 * r.bad3,
                100 * r.density, r.mean_abs_error, 1e3 * seconds);
    if (base_seconds > 0) std::printf("  (%.2fx OpenCV HH time)", seconds / base_seconds);
    std::printf("\n");
}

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
    for (const Size s : {Size{224, 224}, Size{1242, 375}}) {
        Rng rng(2023);
        const SyntheticStereo pair = make_synthetic_stereo(s.w, s.h, 0.9f * float(nd), rng);
        std::printf("\n%zux%zu, %d disparities, %d runs (median)\n", s.h, s.w, nd, runs);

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

        double base = 0;
        Image<float> d;
#if defined(SGM_BENCH_OPENCV)
        {
            auto hh = opencv_matcher(nd, cv::StereoSGBM::MODE_HH, false);
            base = bench::median_seconds(runs, [&] { opencv_disparity(*hh, pair, d); });
            report("OpenCV SGBM MODE_HH (8 paths)", pair, d, base, 0, nd);
            auto w3 = opencv_matcher(nd, cv::StereoSGBM::MODE_SGBM_3WAY, false);
            const double t3 = bench::median_seconds(runs, [&] { opencv_disparity(*w3, pair, d); });
            report("OpenCV SGBM MODE_SGBM_3WAY", pair, d, t3, base, nd);
            auto th = opencv_matcher(nd, 0, true);
            const double tt = bench::median_seconds(runs, [&] { opencv_disparity(*th, pair, d); });
            report("OpenCV SGBM thesis params (3WAY)", pair, d, tt, base, nd);
        }
#endif
        struct Ours {
            const char* name;
            SgmCost cost;
            SgmPaths paths;
        };
        for (const Ours o : {Ours{"parallax census, 8 paths", SgmCost::census, SgmPaths::eight},
                             Ours{"parallax census, 4 paths", SgmCost::census, SgmPaths::four},
                             Ours{"parallax census, 3-way", SgmCost::census, SgmPaths::three_way},
                             Ours{"parallax BT 3x3, 8 paths", SgmCost::birchfield_tomasi, SgmPaths::eight}}) {
            SgmOptions opt;
            opt.num_disparities = nd;
            opt.cost = o.cost;
            opt.paths = o.paths;
            StereoSgm sgm(opt);
            const double t = bench::median_seconds(runs, [&] { sgm.match(pair.left.view(), pair.right.view(), d, &pool); });
            report(o.name, pair, d, t, base, nd);
        }
        {
            SgmOptions opt;
            opt.num_disparities = nd;
            opt.reference_kernels = true;
            StereoSgm sgm(opt);
            const double t = bench::median_seconds(3, [&] { sgm.match(pair.left.view(), pair.right.view(), d, &pool); });
            report("parallax census, 8 paths, scalar", pair, d, t, base, nd);
        }
    }
    return 0;
}
