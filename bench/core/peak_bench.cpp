// bench/core/peak: the machine's FP32 FMA peak for the compiled ISA (bench::peak_gflops), at 1 thread
// and at every hardware thread (each thread timed in its own CPU time), the bar that the compute benches' "% of peak" refers to.
#include "bench.hpp"

#include <cstdio>
#include <thread>

int main(int argc, char** argv)
{
    bench::help(argc, argv, "peak_bench: the FP32 FMA peak (GFLOP/s) of the compiled ISA, register-only FMA chains, 1 thread and all threads.\n"
                            "usage: peak_bench            (no arguments)\n");
    bench::print_machine("peak: FP32 FMA throughput, register-only loop (12 independent chains per thread)");
    std::printf("# load %s; xsimd batch<float>: %zu lanes (%s)\n", bench::load_average().c_str(), xsimd::batch<float>::size,
                xsimd::batch<float>::arch_type::name());
    const unsigned all = std::max(1u, std::thread::hardware_concurrency());
    std::printf("| threads | GFLOP/s | per thread |\n|---|---|---|\n");
    for (unsigned t : {1u, all}) {
        const double g = bench::peak_gflops(t);
        std::printf("| %u | %.1f | %.1f |\n", t, g, g / t);
        if (all == 1) break;
    }
    return 0;
}
