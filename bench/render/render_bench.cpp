// bench/render: stereo pairs per second for both worlds at 64x64 and 224x224, on one core and on
// all cores (each thread renders its own frames into its own targets, as N environments do).
// The baseline is the scalar raster path (the reference the SIMD spans are checked against first).
// Target: >= 5,000 stereo pairs/s per core at 64x64 indoors. One-core numbers are CPU time of the
// rendering thread, so other load on the machine does not inflate them.
// Usage: render_bench [threads] [frames]
#include "bench.hpp"

#include "parallax/core/random.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/render/rasterizer.hpp"
#include "parallax/render/scenes.hpp"
#include "parallax/render/stereo.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <vector>

using namespace parallax;

namespace {
double thread_seconds()
{
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}
// A flight-like path: forward from the spawn line with a slow weave and yaw.
void pose(int i, Eigen::Quaternionf& q, Eigen::Vector3f& p)
{
    const float t = float(i % 2000) / 2000.f;
    p = {-1.8f + 32.f * t, 3.f * std::sin(6.f * t), 3.f};
    q = Eigen::Quaternionf(Eigen::AngleAxisf(0.4f * std::cos(6.f * t), Eigen::Vector3f::UnitZ()));
}
template <class Arch>
void render_pair(const render::World& w, const render::StereoRig& rig, int i, render::RenderTarget& l, render::RenderTarget& r)
{
    Eigen::Quaternionf q;
    Eigen::Vector3f p;
    pose(i, q, p);
    const auto [cl, cr] = rig.cameras(q, p);
    if constexpr (std::is_same_v<Arch, xsimd::default_arch>) {
        render::draw(w.scene, cl, l);
        render::draw(w.scene, cr, r);
    } else {  // the scalar raster reference (visibility only: shading is the same code for both)
        render::detail::rasterize<Arch>(w.scene, cl, cl.intrinsics, l.raster);
        render::detail::rasterize<Arch>(w.scene, cr, cr.intrinsics, r.raster);
    }
}
}  // namespace

int main(int argc, char** argv)
{
    bench::help(argc, argv, "render_bench: stereo pairs per second for both worlds at 64x64 and 224x224, on one core and on all cores, against the scalar raster path.\nusage: render_bench [threads] [frames]\n");
    const std::size_t threads = argc > 1 ? std::size_t(std::atoi(argv[1])) : default_thread_count();
    const int frames = argc > 2 ? std::atoi(argv[2]) : 400;
    bench::print_machine("render: stereo pairs per second");
    std::printf("threads (all-cores runs): %zu, frames per run: %d, median of 5 runs\n\n", threads, frames);
    ThreadPool pool(threads);
    std::printf("%-8s %-8s %7s %9s | %12s %14s %9s | %12s %8s\n", "scene", "size", "objects", "triangles", "pairs/s 1core",
                "raster-only/s", "(scalar)", "pairs/s all", "scaling");
    for (int outdoor = 0; outdoor < 2; ++outdoor) {
        Rng rng(2023);
        const render::World w = outdoor ? render::make_outdoor(render::OutdoorParams::evaluation(), rng)
                                        : render::make_indoor(render::IndoorParams::evaluation(), rng);
        for (int size : {64, 224}) {
            const auto rig = render::StereoRig::asymmetric(render::Intrinsics::from_hfov(size, size, 91.f));
            const int n = size == 64 ? frames : std::max(1, frames / 8);
            // Check: the SIMD visibility buffer equals the scalar reference up to edge pixels.
            {
                render::RenderTarget a, b, c, d;
                render_pair<xsimd::default_arch>(w, rig, 17, a, b);
                render_pair<xsimd::unavailable>(w, rig, 17, c, d);
                std::size_t differ = 0;
                for (std::size_t i = 0; i < std::size_t(size * size); ++i) differ += a.raster.triangle[i] != c.raster.triangle[i];
                if (differ > std::size_t(size * size) / 200) {
                    std::printf("FAIL: SIMD and scalar raster differ at %zu of %d pixels\n", differ, size * size);
                    return 1;
                }
            }
            render::RenderTarget l, r;
            auto cpu_rate = [&](auto arch) {
                using Arch = decltype(arch);
                int i = 0;
                std::vector<double> t;
                render_pair<Arch>(w, rig, 0, l, r);
                for (int run = 0; run < 5; ++run) {
                    const double a = thread_seconds();
                    for (int k = 0; k < n; ++k) render_pair<Arch>(w, rig, i++, l, r);
                    t.push_back(thread_seconds() - a);
                }
                std::sort(t.begin(), t.end());
                return double(n) / t[2];
            };
            const double one = cpu_rate(xsimd::default_arch{});
            // Raster only, SIMD vs scalar: the part the fast path changes.
            auto raster_rate = [&](auto arch) {
                using Arch = decltype(arch);
                std::vector<double> t;
                for (int run = 0; run < 5; ++run) {
                    const double a = thread_seconds();
                    for (int k = 0; k < n; ++k) {
                        Eigen::Quaternionf q;
                        Eigen::Vector3f p;
                        pose(k, q, p);
                        const auto [cl, cr] = rig.cameras(q, p);
                        render::detail::rasterize<Arch>(w.scene, cl, cl.intrinsics, l.raster);
                        render::detail::rasterize<Arch>(w.scene, cr, cr.intrinsics, r.raster);
                    }
                    t.push_back(thread_seconds() - a);
                }
                std::sort(t.begin(), t.end());
                return double(n) / t[2];
            };
            const double raster_simd = raster_rate(xsimd::default_arch{});
            const double raster_scalar = raster_rate(xsimd::unavailable{});
            // All cores: each pool thread renders its own block of frames.
            std::vector<render::RenderTarget> ls(pool.size()), rs(pool.size());
            const int total = n * int(pool.size());
            const double s = bench::median_seconds(5, [&] {
                pool.run_on_all([&](std::size_t tid) {
                    for (int k = 0; k < n; ++k) render_pair<xsimd::default_arch>(w, rig, int(tid) * n + k, ls[tid], rs[tid]);
                });
            });
            const double all = double(total) / s;
            std::printf("%-8s %3dx%-4d %7zu %9zu | %12.0f %14.0f %9.0f | %12.0f %7.1fx\n", outdoor ? "outdoor" : "indoor", size, size,
                        w.scene.objects().size(), w.scene.triangles().size(), one, raster_simd, raster_scalar, all, all / one);
        }
    }
    std::printf("\nraster-only: visibility pass alone, SIMD spans vs the scalar reference (ratio = SIMD / scalar).\n");
    return 0;
}
