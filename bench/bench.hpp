// bench/bench.hpp: the tiny timer every parallax bench uses (cf. xsimd's pico_bench).
//
// `help(argc, argv, text)` answers --help. `median_seconds(runs, f)` runs f once to warm caches, then `runs` times, and returns the median
// wall time. `machine()` names the CPU and compiler so every printed table says where it was made.
// `peak_gflops(threads)` measures the FP32 FMA peak of the compiled ISA, so a compute bench can print
// its GFLOP/s as "% of peak" (bench/core/peak_bench.cpp prints it alone).
//   double s = bench::median_seconds(7, [&] { kernel(); });
#pragma once

#include "parallax/core/detail/simd_include.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <string_view>
#include <thread>
#include <time.h>
#include <vector>

namespace bench {

// `--help` or `-h` anywhere: prints what the bench measures and its usage, and exits 0. The benches
// take positional arguments, so this is all the option parsing they share.
inline void help(int argc, char** argv, const char* text)
{
    for (int i = 1; i < argc; ++i)
        if (std::string_view(argv[i]) == "--help" || std::string_view(argv[i]) == "-h") {
            std::fputs(text, stdout);
            std::exit(0);
        }
}

template <class F>
double median_seconds(int runs, F&& f)
{
    f();
    std::vector<double> t;
    for (int i = 0; i < runs; ++i) {
        const auto a = std::chrono::steady_clock::now();
        f();
        const auto b = std::chrono::steady_clock::now();
        t.push_back(std::chrono::duration<double>(b - a).count());
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

// Repeat f until at least `min_seconds` pass, so short kernels are timed over many calls.
template <class F>
double median_seconds_per_call(int runs, double min_seconds, F&& f)
{
    int reps = 1;
    for (;;) {
        const auto a = std::chrono::steady_clock::now();
        for (int i = 0; i < reps; ++i) f();
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
        if (s >= min_seconds / runs || reps > (1 << 20)) break;
        reps *= 2;
    }
    return median_seconds(runs, [&] { for (int i = 0; i < reps; ++i) f(); }) / reps;
}

inline std::string cpu_model()
{
    std::ifstream in("/proc/cpuinfo");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
    return "unknown CPU";
}

inline std::string compiler()
{
#if defined(__clang__)
    return "clang " __clang_version__;
#elif defined(__GNUC__)
    return "gcc " __VERSION__;
#else
    return "unknown compiler";
#endif
}

inline std::string simd()
{
#if defined(__AVX512F__)
    return "AVX-512";
#elif defined(__AVX2__)
    return "AVX2";
#elif defined(__ARM_NEON)
    return "NEON";
#else
    return "scalar/SSE2";
#endif
}

// The 1-minute load average (/proc/loadavg), so a figure says how busy the machine was.
inline std::string load_average()
{
    std::ifstream f("/proc/loadavg");
    std::string l;
    return f >> l ? l : std::string("unknown");
}

// FP32 FMA peak, measured: every thread runs a register-only loop of independent FMA chains (enough
// chains to cover the FMA latency on two pipes: 4 cycles x 2 pipes needs 8; 12 fit AVX2's 16 and
// AVX-512's 32 registers) and times itself in its own CPU time, so that another process sharing the
// core (a loaded machine) does not halve the figure; the peak is the sum of the threads' rates, the
// best of 5 runs. It is what the silicon does at the clock it runs at now, the bar "% of peak" means.
namespace detail {
template <class B>
[[gnu::noinline]] inline float fma_chains(std::size_t iters, float seed)
{
    constexpr int chains = 12;
    B acc[chains];
    for (int c = 0; c < chains; ++c) acc[c] = B(seed + 0.001f * float(c));
    const B mul(0.9999999f), add(1e-7f);
    for (std::size_t i = 0; i < iters; ++i)
        for (int c = 0; c < chains; ++c) acc[c] = xsimd::fma(acc[c], mul, add);
    B sum = acc[0];
    for (int c = 1; c < chains; ++c) sum += acc[c];
    return xsimd::hadd(sum);
}

inline double thread_cpu_seconds()
{
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}
}  // namespace detail

inline double peak_gflops(unsigned threads = 1)
{
    using B = xsimd::batch<float>;
    constexpr std::size_t iters = std::size_t(1) << 23;
    const double flops = 2.0 * 12 * double(B::size) * double(iters);
    double best = 0;
    for (int run = 0; run < 5; ++run) {
        std::vector<double> rate(threads);
        std::vector<std::thread> pool;
        for (unsigned t = 0; t < threads; ++t)
            pool.emplace_back([&, t] {
                const double a = detail::thread_cpu_seconds();
                const volatile float keep = detail::fma_chains<B>(iters, 1.0f + float(t));
                (void)keep;
                rate[t] = flops / (detail::thread_cpu_seconds() - a) * 1e-9;
            });
        for (auto& th : pool) th.join();
        double sum = 0;
        for (double r : rate) sum += r;
        best = std::max(best, sum);
    }
    return best;
}

inline void print_machine(const char* what)
{
    std::printf("# %s\n# machine: %s, %u hardware threads; compiler: %s; compiled for %s\n", what, cpu_model().c_str(),
                std::thread::hardware_concurrency(), compiler().c_str(), simd().c_str());
}

}  // namespace bench
