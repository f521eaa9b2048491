// bench/gemm: parallax::gemm against plain Eigen and OpenBLAS sgemm, in GFLOP/s, 1 and 2 threads.
//
// Square sizes 256/512/1024 and the Linear shapes of the Swin stages at 64x64, batch 8 (tokens x in
// x out: qkv, proj, MLP up and down). OpenBLAS picks its kernels from the environment at load time,
// so bench/gemm/run.sh runs this twice: as the environment here sets it (OPENBLAS_CORETYPE=Haswell,
// AVX2 kernels) and with OPENBLAS_CORETYPE/OPENBLAS_L2_SIZE unset (its AVX-512 kernels, the bar).
#include "bench.hpp"

#include "parallax/core/gemm.hpp"
#include "parallax/core/random.hpp"

#if PARALLAX_HAVE_OPENBLAS
#include <cblas.h>
extern "C" char* openblas_get_corename(void);
#endif

#include <cmath>
#include <cstdio>
#include <vector>

struct Case {
    const char* name;
    std::size_t m, n, k;
};

int main()
{
    bench::print_machine("gemm: C(MxN) = A(MxK) * B(KxN)^T, float32, row-major (Linear: y = x W^T)");
#if PARALLAX_HAVE_OPENBLAS
    std::printf("# OpenBLAS core: %s (OPENBLAS_CORETYPE=%s)\n", openblas_get_corename(),
                std::getenv("OPENBLAS_CORETYPE") ? std::getenv("OPENBLAS_CORETYPE") : "unset");
#else
    std::printf("# OpenBLAS: not found at build time (install libopenblas-dev)\n");
#endif
    const Case cases[] = {
        {"square 256", 256, 256, 256},           {"square 512", 512, 512, 512},
        {"square 1024", 1024, 1024, 1024},       {"swin s0 qkv 8192x96->288", 8192, 288, 96},
        {"swin s0 mlp1 8192x96->384", 8192, 384, 96}, {"swin s0 mlp2 8192x384->96", 8192, 96, 384},
        {"swin s1 mlp1 2048x192->768", 2048, 768, 192}, {"swin s2 mlp1 512x384->1536", 512, 1536, 384},
        {"swin s3 mlp1 128x768->3072", 128, 3072, 768}, {"swin s3 mlp2 128x3072->768", 128, 768, 3072},
    };
    std::printf("%-30s %3s %10s %10s %10s %8s %8s\n", "case", "thr", "parallax", "eigen", "openblas", "px/eig", "px/blas");
    parallax::Rng rng(1);
    for (const auto& c : cases) {
        std::vector<float> a(c.m * c.k), b(c.n * c.k), y(c.m * c.n), ref(c.m * c.n);
        for (auto& v : a) v = rng.uniform(-1, 1);
        for (auto& v : b) v = rng.uniform(-1, 1);
        // Check the fast path against the reference on a corner before timing it.
        const std::size_t cm = std::min<std::size_t>(c.m, 64);
        parallax::gemm_reference(parallax::Trans::no, parallax::Trans::yes, cm, c.n, c.k, 1.f, a.data(), c.k, b.data(), c.k, 0.f, ref.data(), c.n);
        parallax::gemm(parallax::Trans::no, parallax::Trans::yes, cm, c.n, c.k, 1.f, a.data(), c.k, b.data(), c.k, 0.f, y.data(), c.n);
        double err = 0;
        for (std::size_t i = 0; i < cm * c.n; ++i) err = std::max(err, double(std::abs(y[i] - ref[i])));
        if (err > 1e-3 * std::sqrt(double(c.k))) {
            std::printf("%s: fast path disagrees with the reference (max error %g)\n", c.name, err);
            return 1;
        }
        const double flop = 2.0 * double(c.m) * double(c.n) * double(c.k);
        for (std::size_t threads : {1u, 2u}) {
            parallax::ThreadPool pool(threads);
            const double t_px = bench::median_seconds_per_call(7, 0.3, [&] {
                parallax::gemm(parallax::Trans::no, parallax::Trans::yes, c.m, c.n, c.k, 1.f, a.data(), c.k, b.data(), c.k, 0.f, y.data(), c.n, &pool);
            });
            double t_eigen = NAN;
            if (threads == 1) {  // plain Eigen, single-threaded (EIGEN_DONT_PARALLELIZE)
                using M = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
                Eigen::Map<const M> A(a.data(), c.m, c.k), B(b.data(), c.n, c.k);
                Eigen::Map<M> Y(y.data(), c.m, c.n);
                t_eigen = bench::median_seconds_per_call(7, 0.3, [&] { Y.noalias() = A * B.transpose(); });
            }
            double t_blas = NAN;
#if PARALLAX_HAVE_OPENBLAS
            openblas_set_num_threads(int(threads));
            t_blas = bench::median_seconds_per_call(7, 0.3, [&] {
                cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(c.m), int(c.n), int(c.k), 1.f, a.data(), int(c.k),
                            b.data(), int(c.k), 0.f, y.data(), int(c.n));
            });
#endif
            const double g_px = flop / t_px * 1e-9, g_e = flop / t_eigen * 1e-9, g_b = flop / t_blas * 1e-9;
            std::printf("%-30s %3zu %10.1f %10.1f %10.1f %8.2f %8.2f\n", c.name, threads, g_px, g_e, g_b, g_px / g_e, g_px / g_b);
        }
    }
    return 0;
}
