// bench/stereo/sgm_bench.cpp: parallax::vision::StereoSgm against OpenCV's StereoSGBM on synthetic
// textured pairs with exact ground-truth disparity, at 224x224 and 375x1242, 64 disparities, and on
// rendered pairs of parallax stereo folders (examples/make_stereo_dataset, outdoor and --scene=indoor)
// when they are given.
//
// Time: the median of several runs on the first pair of a set, with the same thread count for both;
// the runs of all matchers are interleaved (one run of each per round), so load from other processes
// falls on all of them alike. Accuracy is pooled over all pairs of a set: 10 synthetic pairs at
// 224x224 and 3 at 375x1242 (one pair's rates swing by more than the gaps between the matchers), and
// up to 40 test pairs of each folder.
// "cpu" is the process CPU time of a run (all threads), less sensitive to that load than wall time.
// Accuracy is printed on two footings, because the matchers trade density for precision differently:
//   "bad>1/bad>3": unmatched pixels count as bad (KITTI/Middlebury style; favours dense output).
//   "matched: err>1/err>3": errors among the pixels the matcher kept, with its density beside it.
//   "kitti: >1/>3": the KITTI stereo devkit's protocol: the holes of each estimate are first filled by
//     background interpolation (vision/disparity_metrics.hpp), then errors are counted over the same
//     pixels as bad>1/bad>3; "density" is that of the estimate before the fill, as KITTI reports it.
// OpenCV's left-right check builds the right view only from the left view's winners, and on these
// pairs invalidates almost nothing; ours searches the right view's own minimum in the same volume
// (Hirschmueller 2008, sec. 3.4) and with the uniqueness test drops more pixels, most of them wrong.
// So the last block compares each of our modes with its OpenCV counterpart (8/4 paths: MODE_HH,
// 3-way: MODE_SGBM_3WAY) on the same mask: the pixels that both matched. Columns x < 64 are skipped
// (both leave them empty); ground-truth pixels occluded in the right view are not counted (rendered
// ground truth is masked with mask_right_occlusions), nor rendered points nearer than the disparity
// range reaches (d > 63: no matcher here can find them); the set's header line says how many.
// OpenCV is compiled in when its headers are on the include path: build with bench/stereo/run.sh
// (adds pkg-config opencv4); the CMake target links it when pkg-config finds opencv4.
//   bench/stereo/run.sh [threads] [stereo_folder...]     # or: build/bench/sgm_bench [threads] [stereo_folder...]
#include "bench.hpp"

#include "parallax/io/json_config.hpp"
#include "parallax/io/read_file.hpp"
#include "parallax/vision/color.hpp"
#include "parallax/vision/disparity_metrics.hpp"
#include "parallax/vision/sgm.hpp"
#include "parallax/vision/stereo_folder.hpp"
#include "parallax/vision/synthetic_stereo.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <string>
#include <string_view>
#include <utility>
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
    bench::help(argc, argv, "sgm_bench: parallax::vision::StereoSgm against OpenCV's StereoSGBM on synthetic pairs with exact disparity and on rendered stereo folders, time and accuracy.\nusage: sgm_bench [threads] [stereo folder ...]\n       bash bench/stereo/run.sh\n");
    const std::size_t threads = argc > 1 ? std::size_t(std::atoi(argv[1])) : default_thread_count();
    bench::print_machine("StereoSgm vs OpenCV StereoSGBM (synthetic and rendered pairs with ground-truth disparity)");
    std::printf("# threads: %zu for both\n", threads);
    ThreadPool pool(threads);
#if defined(SGM_BENCH_OPENCV)
    cv::setNumThreads(int(threads));
    std::printf("# OpenCV %s\n", CV_VERSION);
#else
    std::printf("# OpenCV baseline not compiled in (headers not found): build with bench/stereo/run.sh\n");
#endif
    const int nd = 64;
    const int runs = 11;
    struct Size {
        std::size_t w, h;
    };
    std::vector<std::pair<std::string, std::vector<SyntheticStereo>>> sets;
    std::vector<std::string> notes;  // per set: what the ground truth leaves out
    for (const Size s : {Size{224, 224}, Size{1242, 375}}) {
        char title[128];
        std::snprintf(title, sizeof title, "synthetic %zux%zu", s.h, s.w);
        std::vector<SyntheticStereo> pairs;
        for (std::uint64_t k = 0; k < (s.w == 224 ? 10u : 3u); ++k) {
            Rng rng(2023 + k);  // the first pair (seed 2023) is the one timed
            pairs.push_back(make_synthetic_stereo(s.w, s.h, 0.9f * float(nd), rng));
        }
        sets.push_back({title, std::move(pairs)});
        notes.push_back("occluded pixels are unknown in the generator's ground truth");
    }
    for (int a = 2; a < argc; ++a) {
        // Rendered pairs: ground-truth disparity fx B / depth of the left view; no depth (sky) = unknown.
        StereoFolder folder(argv[a]);
        std::vector<SyntheticStereo> pairs;
        std::size_t known = 0, occluded = 0, beyond = 0;
        for (std::size_t i : folder.indices("test")) {
            if (pairs.size() == 40) break;
            auto smp = folder.load(i);
            SyntheticStereo p{rgb_to_grey(smp.left.view()), rgb_to_grey(smp.right.view()), Image<float>(folder.width(), folder.height(), 1)};
            for (std::size_t k = 0; k < p.disparity.size(); ++k) {
                const float z = smp.depth.data()[k];
                p.disparity.data()[k] = z > 0 ? float(folder.fx() * smp.info.baseline / z) : -1.f;
            }
            const Image<float> all = p.disparity;
            mask_right_occlusions(p.disparity.view());
            for (std::size_t y = 0; y < all.height(); ++y)
                for (std::size_t x = std::size_t(nd); x < all.width(); ++x) {
                    if (!(all(y, x) >= 0)) continue;
                    ++known;
                    if (!valid_disparity(p.disparity(y, x))) ++occluded;
                    else if (p.disparity(y, x) > float(nd - 1)) ++beyond, p.disparity(y, x) = invalid_disparity;
                }
            pairs.push_back(std::move(p));
        }
        const auto bytes = io::read_file(folder.root() / "manifest.json");  // StereoFolder checked it
        const auto manifest = io::parse_json(std::string_view(bytes.data(), bytes.size()), (folder.root() / "manifest.json").string());
        sets.push_back({"rendered " + manifest.value("scene", std::string("?")) + " pairs of " + std::string(argv[a]), std::move(pairs)});
        char note[160];
        std::snprintf(note, sizeof note, "of the pixels with depth, not counted: %.1f%% occluded in the right view, %.1f%% beyond d = %d",
                      known ? 100.0 * double(occluded) / double(known) : 0.0, known ? 100.0 * double(beyond) / double(known) : 0.0, nd - 1);
        notes.push_back(note);
    }
    for (std::size_t set = 0; set < sets.size(); ++set) {
        const auto& [title, pairs] = sets[set];
        if (pairs.empty()) continue;
        std::printf("\n%s: %zu pair(s) of %zux%zu, %d disparities, %d interleaved runs on the first (median time per pair)\n", title.c_str(),
                    pairs.size(), pairs[0].left.height(), pairs[0].left.width(), nd, runs);
        std::printf("  ground truth: %s\n", notes[set].c_str());
        const SyntheticStereo& pair = pairs[0];

        // The vector kernels must reproduce the scalar reference before anything is timed.
        for (const auto& [cost, paths] : {std::pair{SgmCost::census, SgmPaths::eight}, std::pair{SgmCost::census, SgmPaths::three_way},
                                         std::pair{SgmCost::birchfield_tomasi, SgmPaths::eight}}) {
            SgmOptions fast, ref;
            fast.num_disparities = ref.num_disparities = nd;
            fast.cost = ref.cost = cost;
            fast.paths = ref.paths = paths;
            ref.reference_kernels = true;
            const auto a = StereoSgm(fast).match(pair.left.view(), pair.right.view(), &pool);
            const auto b = StereoSgm(ref).match(pair.left.view(), pair.right.view(), &pool);
            if (a.pixels() != b.pixels()) {
                std::printf("FAIL: SIMD and scalar SGM disagree\n");
                return 1;
            }
        }
        std::printf("  check: SIMD kernels == scalar reference, census 8 paths and 3-way, BT 8 paths (%s)\n",
                    vision::detail::sgm_has_simd ? bench::simd().c_str() : "no SIMD");

        struct Matcher {
            std::string name;
            std::function<void(const SyntheticStereo&, Image<float>&)> run;
            int counterpart;  // index of the OpenCV matcher it is compared with, -1: none
        };
        std::vector<Matcher> ms;
#if defined(SGM_BENCH_OPENCV)
        auto hh = opencv_matcher(nd, cv::StereoSGBM::MODE_HH, false);
        auto w3 = opencv_matcher(nd, cv::StereoSGBM::MODE_SGBM_3WAY, false);
        auto th = opencv_matcher(nd, 0, true);
        ms.push_back({"OpenCV SGBM MODE_HH (8 paths)", [&](const SyntheticStereo& p, Image<float>& d) { opencv_disparity(*hh, p, d); }, -1});
        ms.push_back({"OpenCV SGBM MODE_SGBM_3WAY", [&](const SyntheticStereo& p, Image<float>& d) { opencv_disparity(*w3, p, d); }, -1});
        ms.push_back({"OpenCV SGBM thesis params (3WAY)", [&](const SyntheticStereo& p, Image<float>& d) { opencv_disparity(*th, p, d); }, -1});
        const int cv_hh = 0, cv_3way = 1;
#else
        const int cv_hh = -1, cv_3way = -1;
#endif
        struct Ours {
            const char* name;
            SgmCost cost;
            SgmPaths paths;
            bool reference;
            int counterpart;
        };
        std::vector<StereoSgm> sgms;
        sgms.reserve(8);
        for (const Ours o : {Ours{"parallax census, 8 paths", SgmCost::census, SgmPaths::eight, false, cv_hh},
                             Ours{"parallax census, 4 paths", SgmCost::census, SgmPaths::four, false, cv_hh},
                             Ours{"parallax census, 3-way", SgmCost::census, SgmPaths::three_way, false, cv_3way},
                             Ours{"parallax BT 3x3, 8 paths", SgmCost::birchfield_tomasi, SgmPaths::eight, false, cv_hh},
                             Ours{"parallax census, 8 paths, scalar", SgmCost::census, SgmPaths::eight, true, cv_hh},
                             Ours{"parallax census, 3-way, scalar", SgmCost::census, SgmPaths::three_way, true, cv_3way},
                             Ours{"parallax BT 3x3, 8 paths, scalar", SgmCost::birchfield_tomasi, SgmPaths::eight, true, cv_hh}}) {
            SgmOptions opt;
            opt.num_disparities = nd;
            opt.cost = o.cost;
            opt.paths = o.paths;
            opt.reference_kernels = o.reference;
            sgms.emplace_back(opt);
            StereoSgm* sgm = &sgms.back();
            ms.push_back({o.name, [sgm, &pool](const SyntheticStereo& p, Image<float>& d) { sgm->match(p.left.view(), p.right.view(), d, &pool); },
                          o.counterpart});
        }

        // Time on the first pair: a warm-up run of each, then `runs` rounds of one run of each.
        std::vector<Image<float>> out(ms.size());
        // CPU time of the whole process (all threads, OpenCV's included) beside wall time: on a shared
        // machine wall time also counts waits for a core, CPU time shows the work.
        auto cpu_now = [] {
            timespec ts{};
            clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
            return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
        };
        std::vector<std::vector<double>> times(ms.size()), cpus(ms.size());
        for (std::size_t m = 0; m < ms.size(); ++m) ms[m].run(pair, out[m]);
        for (int r = 0; r < runs; ++r)
            for (std::size_t m = 0; m < ms.size(); ++m) {
                const double c0 = cpu_now();
                const auto t0 = std::chrono::steady_clock::now();
                ms[m].run(pair, out[m]);
                times[m].push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
                cpus[m].push_back(cpu_now() - c0);
            }
        std::vector<double> median(ms.size()), median_cpu(ms.size());
        for (std::size_t m = 0; m < ms.size(); ++m) {
            std::sort(times[m].begin(), times[m].end());
            std::sort(cpus[m].begin(), cpus[m].end());
            median[m] = times[m][times[m].size() / 2];
            median_cpu[m] = cpus[m][cpus[m].size() / 2];
        }

        // Accuracy pooled over all pairs of the set; disparities kept for the common-mask comparison.
        std::vector<std::vector<Image<float>>> disp(ms.size(), std::vector<Image<float>>(pairs.size()));
        for (std::size_t m = 0; m < ms.size(); ++m)
            for (std::size_t i = 0; i < pairs.size(); ++i) ms[m].run(pairs[i], disp[m][i]);
        struct Count {
            std::size_t pixels = 0, matched = 0, err1 = 0, err3 = 0;
            double abs = 0;
        };
        // Pixels with ground truth, x >= nd, and (when `mask` is given) matched by the other matcher too.
        auto count = [&](std::size_t m, int mask) {
            Count c;
            for (std::size_t i = 0; i < pairs.size(); ++i) {
                const auto& gt = pairs[i].disparity;
                for (std::size_t y = 0; y < gt.height(); ++y)
                    for (std::size_t x = std::size_t(nd); x < gt.width(); ++x) {
                        const float g = gt(y, x), e = disp[m][i](y, x);
                        if (!(g >= 0)) continue;
                        if (mask >= 0 && (!valid_disparity(e) || !valid_disparity(disp[std::size_t(mask)][i](y, x)))) continue;
                        ++c.pixels;
                        if (!valid_disparity(e)) continue;
                        ++c.matched;
                        const double err = std::abs(double(e) - double(g));
                        c.abs += err, c.err1 += err > 1, c.err3 += err > 3;
                    }
            }
            return c;
        };
        auto pct = [](std::size_t a, std::size_t b) { return b ? 100.0 * double(a) / double(b) : 0.0; };
        // KITTI protocol, pooled over the pairs like the counts above: each pair's rate times its pixels.
        auto kitti = [&](std::size_t m) {
            double bad1 = 0, bad3 = 0, pixels = 0;
            for (std::size_t i = 0; i < pairs.size(); ++i) {
                const auto r = bad_pixel_rates_interpolated(pairs[i].disparity.view(), disp[m][i].view(), std::size_t(nd));
                bad1 += r.bad1 * double(r.pixels), bad3 += r.bad3 * double(r.pixels), pixels += double(r.pixels);
            }
            return std::pair{pixels > 0 ? 100.0 * bad1 / pixels : 0.0, pixels > 0 ? 100.0 * bad3 / pixels : 0.0};
        };
        std::printf("  %-34s %8s %8s %8s | kitti: %6s %6s | matched: %6s %6s %6s | %9s %9s\n", "", "bad>1", "bad>3", "density", ">1", ">3", "err>1", "err>3",
                    "mae", "time", "cpu");
        for (std::size_t m = 0; m < ms.size(); ++m) {
            const Count c = count(m, -1);
            const std::size_t unmatched = c.pixels - c.matched;
            const auto [k1, k3] = kitti(m);
            std::printf("  %-34s %7.2f%% %7.2f%% %7.2f%% |        %5.2f%% %5.2f%% |          %5.2f%% %5.2f%% %6.3f | %6.2f ms", ms[m].name.c_str(),
                        pct(c.err1 + unmatched, c.pixels), pct(c.err3 + unmatched, c.pixels), pct(c.matched, c.pixels), k1, k3, pct(c.err1, c.matched),
                        pct(c.err3, c.matched), c.matched ? c.abs / double(c.matched) : 0.0, 1e3 * median[m]);
            std::printf(" %6.2f ms", 1e3 * median_cpu[m]);
            if (ms[m].counterpart >= 0)
                std::printf("  (%.2fx %s)", median[m] / median[std::size_t(ms[m].counterpart)], ms[m].counterpart == cv_3way ? "OpenCV 3WAY" : "OpenCV HH");
            std::printf("\n");
        }
        if (cv_hh >= 0) {
            std::printf("  same mask (pixels both matched), ours vs its OpenCV counterpart:\n");
            for (std::size_t m = 0; m < ms.size(); ++m) {
                if (ms[m].counterpart < 0) continue;
                const auto k = std::size_t(ms[m].counterpart);
                const Count a = count(m, int(k)), b = count(k, int(m));
                std::printf("    %-32s %5.2f%% of pixels: err>1 %5.2f%% vs %5.2f%%  err>3 %5.2f%% vs %5.2f%%  mae %.3f vs %.3f px\n", ms[m].name.c_str(),
                            pct(a.pixels, count(m, -1).pixels), pct(a.err1, a.pixels), pct(b.err1, b.pixels), pct(a.err3, a.pixels), pct(b.err3, b.pixels),
                            a.pixels ? a.abs / double(a.pixels) : 0.0, b.pixels ? b.abs / double(b.pixels) : 0.0);
            }
        }
    }
    return 0;
}
