// bench/core: the xsimd kernels of core/kernels.hpp against their scalar references, float32.
//
// Each kernel runs over 1M elements (4 MB: the size of a 64x64x64 activation batch of 16), LayerNorm
// rows over 10,922 rows of 96 features (Swin stage 0), single-threaded; then the LayerNorm and GELU
// layers with 1 and 2 pool threads. The references are compiled with the same -O3 -march=native, so
// the compiler may vectorise the simple ones (relu, axpy) itself; the transcendental ones (erf, exp,
// tanh) it cannot, which is where the fast path pays. Results are checked against the reference first.
#include "bench.hpp"

#include "parallax/core/kernels.hpp"
#include "parallax/core/random.hpp"
#include "parallax/layers/gelu.hpp"
#include "parallax/layers/layer_norm.hpp"

#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

namespace k = parallax::kernels;

namespace {
bool close(const std::vector<float>& a, const std::vector<float>& b, double tol)
{
    for (std::size_t i = 0; i < a.size(); ++i)
        if (std::abs(double(a[i]) - double(b[i])) > tol * (1 + std::abs(double(b[i])))) return false;
    return true;
}
void row(const char* name, double t_fast, double t_ref, double bytes)
{
    std::printf("%-28s %10.1f %10.1f %8.2f %10.2f\n", name, t_fast * 1e6, t_ref * 1e6, t_ref / t_fast, bytes / t_fast * 1e-9);
}
}  // namespace

int main(int argc, char** argv)
{
    bench::help(argc, argv, "kernels_bench: the xsimd kernels of core/kernels.hpp against their scalar references, float32 (1M elements, LayerNorm rows of Swin stage 0).\nusage: kernels_bench            (no arguments)\n");
    bench::print_machine("kernels: xsimd fast path vs scalar reference, float32, 1 thread (layers: 1 and 2 threads)");
    std::printf("# fast path uses xsimd for float: %s (arch %s)\n", k::uses_simd<float> ? "yes" : "NO",
#if !defined(PARALLAX_NO_SIMD) && !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
                xsimd::default_arch::name()
#else
                "none"
#endif
    );
    const std::size_t n = std::size_t{1} << 20;
    parallax::Rng rng(1);
    std::vector<float> x(n), dy(n), y(n), yr(n), dx(n), dxr(n);
    for (auto& v : x) v = rng.uniform(-4.f, 4.f);
    for (auto& v : dy) v = rng.uniform(-1.f, 1.f);

    struct Case {
        const char* name;
        std::function<void()> fast, ref;
        const std::vector<float>* out_fast;
        const std::vector<float>* out_ref;
        double tol;
        double bytes;
    };
    const double b2 = 8.0 * n, b3 = 12.0 * n;
    std::vector<Case> cases = {
        {"relu_forward", [&] { k::relu_forward(x.data(), y.data(), n); }, [&] { k::reference::relu_forward(x.data(), yr.data(), n); }, &y, &yr, 0, b2},
        {"relu_backward", [&] { k::relu_backward(x.data(), dy.data(), dx.data(), n); }, [&] { k::reference::relu_backward(x.data(), dy.data(), dxr.data(), n); }, &dx, &dxr, 0, b3},
        {"gelu_forward", [&] { k::gelu_forward(x.data(), y.data(), n); }, [&] { k::reference::gelu_forward(x.data(), yr.data(), n); }, &y, &yr, 2e-6, b2},
        {"gelu_backward", [&] { k::gelu_backward(x.data(), dy.data(), dx.data(), n); }, [&] { k::reference::gelu_backward(x.data(), dy.data(), dxr.data(), n); }, &dx, &dxr, 2e-6, b3},
        {"tanh_forward", [&] { k::tanh_forward(x.data(), y.data(), n); }, [&] { k::reference::tanh_forward(x.data(), yr.data(), n); }, &y, &yr, 2e-6, b2},
        {"sigmoid_forward", [&] { k::sigmoid_forward(x.data(), y.data(), n); }, [&] { k::reference::sigmoid_forward(x.data(), yr.data(), n); }, &y, &yr, 2e-6, b2},
        {"sigmoid_backward", [&] { k::sigmoid_backward(x.data(), dy.data(), dx.data(), n); }, [&] { k::reference::sigmoid_backward(x.data(), dy.data(), dxr.data(), n); }, &dx, &dxr, 2e-6, b3},
        {"axpy", [&] { k::axpy(0.5f, x.data(), y.data(), n); }, [&] { k::reference::axpy(0.5f, x.data(), yr.data(), n); }, nullptr, nullptr, 0, b3},
    };
    const std::size_t C = 96, rows = n / C;
    std::vector<float> w(C), bias(C), dw(C), db(C), dwr(C), dbr(C);
    for (auto& v : w) v = rng.uniform(0.5f, 1.5f);
    for (auto& v : bias) v = rng.uniform(-1.f, 1.f);
    std::vector<k::RowStats<float>> st(rows);
    cases.push_back({"layer_norm_row_forward x96",
                     [&] { for (std::size_t r = 0; r < rows; ++r) st[r] = k::layer_norm_row_forward(x.data() + r * C, w.data(), bias.data(), y.data() + r * C, C, 1e-5f); },
                     [&] { for (std::size_t r = 0; r < rows; ++r) st[r] = k::reference::layer_norm_row_forward(x.data() + r * C, w.data(), bias.data(), yr.data() + r * C, C, 1e-5f); },
                     &y, &yr, 1e-5, 8.0 * rows * C});
    cases.push_back({"layer_norm_row_backward x96",
                     [&] { for (std::size_t r = 0; r < rows; ++r) k::layer_norm_row_backward(x.data() + r * C, dy.data() + r * C, w.data(), st[r], dx.data() + r * C, dw.data(), db.data(), C); },
                     [&] { for (std::size_t r = 0; r < rows; ++r) k::reference::layer_norm_row_backward(x.data() + r * C, dy.data() + r * C, w.data(), st[r], dxr.data() + r * C, dwr.data(), dbr.data(), C); },
                     &dx, &dxr, 1e-4, 12.0 * rows * C});

    std::printf("%-28s %10s %10s %8s %10s\n", "kernel", "fast us", "ref us", "speedup", "fast GB/s");
    for (auto& c : cases) {
        c.fast();
        c.ref();
        if (c.out_fast && !close(*c.out_fast, *c.out_ref, c.tol)) {
            std::printf("%s: the fast path disagrees with the reference\n", c.name);
            return 1;
        }
        const double t_fast = bench::median_seconds_per_call(7, 0.3, c.fast);
        const double t_ref = bench::median_seconds_per_call(7, 0.3, c.ref);
        row(c.name, t_fast, t_ref, c.bytes);
    }

    // The layers on a Swin stage-0 batch, cut across the pool.
    using Tokens = parallax::Shape<1024, 96>;
    parallax::Tensor<Tokens> tx(16), ty, tdy(16), tdx;
    parallax::fill_uniform(tx, rng, -2.f, 2.f);
    parallax::fill_uniform(tdy, rng, -1.f, 1.f);
    parallax::LayerNormLayer<Tokens> ln;
    parallax::GELULayer<Tokens> gelu;
    std::printf("\n%-34s %3s %10s %10s\n", "layer (batch 16 x 1024 x 96)", "thr", "fwd us", "bwd us");
    for (std::size_t threads : {1u, 2u}) {
        parallax::ThreadPool pool(threads);
        parallax::Context ctx{parallax::Mode::train, &pool};
        decltype(ln)::Cache lc;
        decltype(gelu)::Cache gc;
        const double lf = bench::median_seconds_per_call(7, 0.3, [&] { ln.forward(tx, ty, lc, ctx); });
        const double lb = bench::median_seconds_per_call(7, 0.3, [&] { ln.backward(tx, ty, tdy, tdx, lc, ctx); });
        const double gf = bench::median_seconds_per_call(7, 0.3, [&] { gelu.forward(tx, ty, gc, ctx); });
        const double gb = bench::median_seconds_per_call(7, 0.3, [&] { gelu.backward(tx, ty, tdy, tdx, gc, ctx); });
        std::printf("%-34s %3zu %10.1f %10.1f\n", "LayerNorm(96)", threads, lf * 1e6, lb * 1e6);
        std::printf("%-34s %3zu %10.1f %10.1f\n", "GELU", threads, gf * 1e6, gb * 1e6);
    }
    return 0;
}
