// bench/gemm: parallax::gemm against Eigen's GEBP and OpenBLAS sgemm, in GFLOP/s, 1 and 2 threads.
//
// Square sizes, the Linear shapes of the Swin stages at 64x64 batch 8 (y = x W^T) and the im2col
// GEMMs of the CNN U-Net's 3x3 convs at 64x64 batch 8: forward y = col W^T, backward dW = dY^T col
// and dcol = dY W. "eigen" is parallax's previous path (Eigen GEBP, panels across the same pool).
// OpenBLAS picks its kernels at load time, so bench/gemm/run.sh runs this twice: as the environment
// sets it (OPENBLAS_CORETYPE=Haswell, AVX2) and with its CPU detection free (AVX-512, the bar).
// The main columns are GFLOP per CPU-second of each working thread (the thread's clock for one
// thread, the process clock / 2 for two), which other jobs on a shared machine do not inflate; the
// wall columns are the fastest wall-clock sample, the honest 2-thread speed when the machine is free.
// Usage: gemm_bench [runs] [name filter]
#include "bench.hpp"

#include "parallax/core/gemm.hpp"
#include "parallax/core/random.hpp"

#if PARALLAX_HAVE_OPENBLAS
#include <cblas.h>
extern "C" char* openblas_get_corename(void);
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>

namespace {

using parallax::Trans;

struct Case {
    const char* name;
    Trans ta, tb;
    std::size_t m, n, k;
};

enum class Clock { thread_cpu, process_cpu, wall };

double now(Clock clock)
{
    if (clock == Clock::wall) return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    timespec t{};
    clock_gettime(clock == Clock::thread_cpu ? CLOCK_THREAD_CPUTIME_ID : CLOCK_PROCESS_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// Seconds per call of f, from samples of `reps` calls each lasting ~min_seconds / samples. On a CPU
// clock, the median of `runs` samples. On the wall clock, which a machine shared with other jobs
// only ever slows down, the fastest of 3 x runs samples: the estimate of the unshared time.
template <class F>
double seconds_per_call(Clock clock, int runs, double min_seconds, F&& f)
{
    const int samples = clock == Clock::wall ? 3 * runs : runs;
    f();
    int reps = 1;
    for (;;) {
        const double a = now(clock);
        for (int i = 0; i < reps; ++i) f();
        if (now(clock) - a >= min_seconds / samples || reps > (1 << 20)) break;
        reps *= 2;
    }
    std::vector<double> t;
    for (int r = 0; r < samples; ++r) {
        const double a = now(clock);
        for (int i = 0; i < reps; ++i) f();
        t.push_back((now(clock) - a) / reps);
    }
    std::sort(t.begin(), t.end());
    return clock == Clock::wall ? t.front() : t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv)
{
    bench::help(argc, argv, "gemm_bench: parallax::gemm against Eigen's GEBP and OpenBLAS sgemm, in GFLOP/s, 1 and 2 threads.\nusage: gemm_bench [runs] [name filter]\n       bash bench/gemm/run.sh   (both OpenBLAS kernel choices)\n");
    const int runs = argc > 1 ? std::max(1, std::atoi(argv[1])) : 7;
    const char* filter = argc > 2 ? argv[2] : "";
    bench::print_machine("gemm: C(MxN) = op(A) op(B), float32, row-major; N = no transpose, T = transposed");
    std::printf("# parallax fast path: %s. GFLOP/s per thread-CPU-second, median of %d (1 thread: the thread's clock; 2 threads:\n"
                "# the process clock / 2); wall: GFLOP/s on the wall clock, fastest of %d\n",
                parallax::gemm_has_fast_path<float> ? "packed xsimd kernel" : "none (Eigen GEBP)", runs, 3 * runs);
#if PARALLAX_HAVE_OPENBLAS
    std::printf("# OpenBLAS core: %s (OPENBLAS_CORETYPE=%s)\n", openblas_get_corename(),
                std::getenv("OPENBLAS_CORETYPE") ? std::getenv("OPENBLAS_CORETYPE") : "unset");
#else
    std::printf("# OpenBLAS: not found at build time (install libopenblas-dev)\n");
#endif
    constexpr Trans N = Trans::no, T = Trans::yes;
    const Case cases[] = {
        {"square 256", N, T, 256, 256, 256},
        {"square 512", N, T, 512, 512, 512},
        {"square 1024", N, T, 1024, 1024, 1024},
        {"square 1024 NN", N, N, 1024, 1024, 1024},
        {"swin s0 qkv 8192x96->288", N, T, 8192, 288, 96},
        {"swin s0 mlp1 8192x96->384", N, T, 8192, 384, 96},
        {"swin s0 mlp2 8192x384->96", N, T, 8192, 96, 384},
        {"swin s1 mlp1 2048x192->768", N, T, 2048, 768, 192},
        {"swin s2 mlp1 512x384->1536", N, T, 512, 1536, 384},
        {"swin s3 mlp1 128x768->3072", N, T, 128, 3072, 768},
        {"swin s3 mlp2 128x3072->768", N, T, 128, 768, 3072},
        // im2col GEMMs, M = 8 images x pixels, K = 3 x 3 x In.
        {"conv1 fwd 32768x27->56", N, T, 32768, 56, 27},
        {"conv2 fwd 8192x504->112", N, T, 8192, 112, 504},
        {"conv3 fwd 2048x1008->224", N, T, 2048, 224, 1008},
        {"conv4 fwd 512x2016->448", N, T, 512, 448, 2016},
        {"conv1 dW 56x27 K=32768", T, N, 56, 27, 32768},
        {"conv2 dW 112x504 K=8192", T, N, 112, 504, 8192},
        {"conv3 dW 224x1008 K=2048", T, N, 224, 1008, 2048},
        {"conv4 dW 448x2016 K=512", T, N, 448, 2016, 512},
        {"conv1 dcol 32768x56->27", N, N, 32768, 27, 56},
        {"conv2 dcol 8192x112->504", N, N, 8192, 504, 112},
        {"conv3 dcol 2048x224->1008", N, N, 2048, 1008, 224},
        {"conv4 dcol 512x448->2016", N, N, 512, 2016, 448},
    };
    const double peak[3] = {NAN, bench::peak_gflops(1), bench::peak_gflops(2)};  // on the CPU clock, as the main columns
    std::printf("# FP32 FMA peak: %.0f GFLOP/s (1 thread), %.0f (2 threads); %%pk = parallax's column as %% of it\n", peak[1], peak[2]);
    std::printf("%-28s %2s %3s %9s %5s %9s %9s %7s %7s %9s %9s\n", "case", "op", "thr", "parallax", "%pk", "eigen", "openblas", "px/eig",
                "px/blas", "wall:px", "wall:blas");
    parallax::Rng rng(1);
    for (const auto& c : cases) {
        if (!std::strstr(c.name, filter)) continue;
        const std::size_t lda = c.ta == N ? c.k : c.m, ldb = c.tb == N ? c.n : c.k;
        std::vector<float> a(c.m * c.k), b(c.n * c.k), y(c.m * c.n), ref(c.m * c.n);
        for (auto& v : a) v = rng.uniform(-1, 1);
        for (auto& v : b) v = rng.uniform(-1, 1);
        auto run_px = [&](parallax::ThreadPool* pool) {
            parallax::gemm(c.ta, c.tb, c.m, c.n, c.k, 1.f, a.data(), lda, b.data(), ldb, 0.f, y.data(), c.n, pool);
        };
        // Check the whole product, on the pool, against the reference on its first and last rows.
        {
            parallax::ThreadPool pool(2);
            run_px(&pool);
            double err = 0;
            const std::size_t rows = std::min<std::size_t>(c.m, 8);
            for (std::size_t r0 : {std::size_t{0}, c.m - rows}) {
                const float* a0 = c.ta == N ? a.data() + r0 * lda : a.data() + r0;
                parallax::gemm_reference(c.ta, c.tb, rows, c.n, c.k, 1.f, a0, lda, b.data(), ldb, 0.f, ref.data(), c.n);
                for (std::size_t i = 0; i < rows * c.n; ++i) err = std::max(err, double(std::abs(y[r0 * c.n + i] - ref[i])));
            }
            if (!(err <= 1e-4 * std::sqrt(double(c.k)))) {
                std::printf("%s: fast path disagrees with the reference (max error %g)\n", c.name, err);
                return 1;
            }
        }
        const double flop = 2.0 * double(c.m) * double(c.n) * double(c.k);
        const char op[3] = {c.ta == N ? 'N' : 'T', c.tb == N ? 'N' : 'T', 0};
        for (std::size_t threads : {1u, 2u}) {
            parallax::ThreadPool pool(threads);
            // CPU seconds per thread: the work each core does, which sharing the machine does not
            // inflate. Idle waits in the pool cost none; OpenBLAS's spinning workers do count.
            const Clock cpu = threads == 1 ? Clock::thread_cpu : Clock::process_cpu;
            const double per = double(threads);
            auto px = [&] { run_px(&pool); };
            auto eigen = [&] {
                parallax::detail::gemm_eigen(c.ta, c.tb, c.m, c.n, c.k, 1.f, a.data(), lda, b.data(), ldb, 0.f, y.data(), c.n, &pool);
            };
            const double t_px = seconds_per_call(cpu, runs, 0.3, px) / per, w_px = seconds_per_call(Clock::wall, runs, 0.3, px);
            const double t_eigen = seconds_per_call(cpu, runs, 0.3, eigen) / per;
            double t_blas = NAN, w_blas = NAN;
#if PARALLAX_HAVE_OPENBLAS
            openblas_set_num_threads(int(threads));
            auto blas = [&] {
                cblas_sgemm(CblasRowMajor, c.ta == N ? CblasNoTrans : CblasTrans, c.tb == N ? CblasNoTrans : CblasTrans, int(c.m),
                            int(c.n), int(c.k), 1.f, a.data(), int(lda), b.data(), int(ldb), 0.f, y.data(), int(c.n));
            };
            t_blas = seconds_per_call(cpu, runs, 0.3, blas) / per;
            w_blas = seconds_per_call(Clock::wall, runs, 0.3, blas);
            openblas_set_num_threads(1);  // its idle workers spin for a while and would take the next rows' cores
#endif
            auto g = [&](double t) { return flop / t * 1e-9; };
            std::printf("%-28s %2s %3zu %9.1f %5.1f %9.1f %9.1f %7.2f %7.2f %9.1f %9.1f\n", c.name, op, threads, g(t_px), 100 * g(t_px) / peak[threads],
                        g(t_eigen), g(t_blas), t_eigen / t_px, t_blas / t_px, g(w_px), g(w_blas));
            std::fflush(stdout);
        }
    }
    return 0;
}
