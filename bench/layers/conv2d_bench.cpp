// bench/layers/conv2d: the CNN U-Net's 3x3 convs (SPEC §1.4) at 64x64 input, paper (e*) and CPU (c*)
// presets, batch 8, forward and forward+backward, for a naive loop, parallax::Conv2d and PyTorch, in GFLOP/s, 1 and 2 threads.
//
// Each shape is first checked against the naive loop (forward, dx, dW, db on one image). The naive
// loop is timed on one image and scaled to the batch. PyTorch runs in the same program through
// bench/layers/conv2d_torch.py (Debian's /usr/bin/python3 with python3-torch, MKL-DNN), in the
// faster of NCHW and channels_last, with OpenBLAS CPU detection free and passive OpenMP waits.
// One-thread rows are timed twice: wall time, and process CPU time, which a machine shared with
// other jobs does not inflate (wall time there counts the time the scheduler gave to others).
// Usage: conv2d_bench [runs]
#include "bench.hpp"

#include "parallax/layers/conv2d.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace {

struct Row {
    std::string name;
    std::size_t threads;
    bool cpu_clock;
    double flop, naive, fwd, fwdbwd;
};

double cpu_seconds()
{
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// bench::median_seconds on the process CPU clock.
template <class F>
double median_cpu_seconds(int runs, F&& f)
{
    f();
    std::vector<double> t;
    for (int i = 0; i < runs; ++i) {
        const double a = cpu_seconds();
        f();
        t.push_back(cpu_seconds() - a);
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

template <class L>
void naive_forward(const L& l, const float* x, float* y)
{
    constexpr std::size_t H = L::height, W = L::width, C = L::in_channels, K = L::kernel, O = L::out_channels;
    for (std::size_t oh = 0; oh < L::out_height; ++oh)
        for (std::size_t ow = 0; ow < L::out_width; ++ow)
            for (std::size_t o = 0; o < O; ++o) {
                float acc = l.bias.value[o];
                for (std::size_t kh = 0; kh < K; ++kh)
                    for (std::size_t kw = 0; kw < K; ++kw) {
                        const long ih = long(oh * L::stride + kh) - long(L::padding), iw = long(ow * L::stride + kw) - long(L::padding);
                        if (ih < 0 || iw < 0 || ih >= long(H) || iw >= long(W)) continue;
                        const float* xp = x + (std::size_t(ih) * W + std::size_t(iw)) * C;
                        const float* wp = l.weight.data() + ((o * K + kh) * K + kw) * C;
                        for (std::size_t c = 0; c < C; ++c) acc += wp[c] * xp[c];
                    }
                y[(oh * L::out_width + ow) * O + o] = acc;
            }
}

template <class L>
void naive_backward(const L& l, const float* x, const float* dy, std::vector<double>& dx, std::vector<double>& dw,
                    std::vector<double>& db)
{
    constexpr std::size_t H = L::height, W = L::width, C = L::in_channels, K = L::kernel, O = L::out_channels;
    dx.assign(H * W * C, 0);
    dw.assign(O * K * K * C, 0);
    db.assign(O, 0);
    for (std::size_t oh = 0; oh < L::out_height; ++oh)
        for (std::size_t ow = 0; ow < L::out_width; ++ow)
            for (std::size_t o = 0; o < O; ++o) {
                const double g = dy[(oh * L::out_width + ow) * O + o];
                db[o] += g;
                for (std::size_t kh = 0; kh < K; ++kh)
                    for (std::size_t kw = 0; kw < K; ++kw) {
                        const long ih = long(oh * L::stride + kh) - long(L::padding), iw = long(ow * L::stride + kw) - long(L::padding);
                        if (ih < 0 || iw < 0 || ih >= long(H) || iw >= long(W)) continue;
                        const std::size_t xo = (std::size_t(ih) * W + std::size_t(iw)) * C, wo = ((o * K + kh) * K + kw) * C;
                        for (std::size_t c = 0; c < C; ++c) {
                            dx[xo + c] += g * l.weight.value[wo + c];
                            dw[wo + c] += g * x[xo + c];
                        }
                    }
            }
}

double max_rel(const float* got, const std::vector<double>& want)
{
    double scale = 0, err = 0;
    for (double v : want) scale = std::max(scale, std::abs(v));
    for (std::size_t i = 0; i < want.size(); ++i) err = std::max(err, std::abs(double(got[i]) - want[i]));
    return err / std::max(scale, 1e-30);
}

template <std::size_t H, std::size_t C, std::size_t Out>
bool run(const char* name, std::size_t batch, int runs, std::vector<Row>& rows, std::string& torch_input)
{
    using L = parallax::Conv2dLayer<parallax::Shape<H, H, C>, Out, 3, 1, 1, true, float>;
    const std::string key(name, std::string_view(name).find(' '));  // names hold a space; the script gets the first word
    torch_input += key + " " + std::to_string(batch) + " " + std::to_string(H) + " " + std::to_string(H) + " " +
                   std::to_string(C) + " " + std::to_string(Out) + " 3 1 1\n";
    parallax::Rng rng(1);
    L l;
    l.init(rng);
    parallax::Tensor<typename L::in_shape> x(batch), dx;
    parallax::Tensor<typename L::out_shape> y, dy(batch);
    parallax::fill_uniform(x, rng, -1.f, 1.f);
    parallax::fill_uniform(dy, rng, -1.f, 1.f);
    typename L::Cache cache;

    // Correctness on image 0 first: the timings below are of a checked kernel.
    {
        parallax::Context ctx;
        parallax::zero_grad(l);
        l.forward(x, y, cache, ctx);
        l.backward(x, y, dy, dx, cache, ctx);
        std::vector<float> ry(L::out_shape::size);
        naive_forward(l, x.data(), ry.data());
        std::vector<double> ryd(ry.begin(), ry.end()), rdx, rdw, rdb;
        // dW and db of the layer hold the whole batch; check them on a batch-1 pass.
        auto x1 = x.samples(0, 1);
        auto dy1 = dy.samples(0, 1);
        parallax::Tensor<typename L::out_shape> y1;
        parallax::Tensor<typename L::in_shape> dx1;
        parallax::zero_grad(l);
        l.forward(x1, y1, cache, ctx);
        l.backward(x1, y1, dy1, dx1, cache, ctx);
        naive_backward(l, x.data(), dy.data(), rdx, rdw, rdb);
        const double e[4] = {max_rel(y.data(), ryd), max_rel(dx1.data(), rdx), max_rel(l.weight.grad.data(), rdw),
                             max_rel(l.bias.grad.data(), rdb)};
        for (double v : e)
            if (!(v < 1e-4)) {
                std::printf("%s: parallax disagrees with the naive loop (relative errors y %g dx %g dW %g db %g)\n", name, e[0],
                            e[1], e[2], e[3]);
                return false;
            }
    }
    const double flop = 2.0 * double(batch) * double(L::out_height * L::out_width) * double(Out) * double(9 * C);
    std::vector<float> ry(L::out_shape::size);
    const double naive = median_cpu_seconds(1, [&] { naive_forward(l, x.data(), ry.data()); }) * double(batch);
    for (std::size_t threads : {1u, 2u}) {
        parallax::ThreadPool pool(threads);
        parallax::Context ctx;
        ctx.pool = &pool;
        auto fwd = [&] { l.forward(x, y, cache, ctx); };
        auto fb = [&] {
            l.forward(x, y, cache, ctx);
            l.backward(x, y, dy, dx, cache, ctx);
        };
        if (threads == 1) rows.push_back({name, threads, true, flop, naive, median_cpu_seconds(runs, fwd), median_cpu_seconds(runs, fb)});
        rows.push_back({name, threads, false, flop, naive, bench::median_seconds(runs, fwd), bench::median_seconds(runs, fb)});
    }
    return true;
}

}  // namespace

int main(int argc, char** argv)
{
    bench::help(argc, argv, "conv2d_bench: the CNN U-Net's 3x3 convs at 64x64, paper and CPU presets, batch 8, forward and forward+backward, for a naive loop, parallax::Conv2d and PyTorch, in GFLOP/s.\nusage: conv2d_bench [runs]\n");
    const int runs = argc > 1 ? std::atoi(argv[1]) : 5;
    bench::print_machine("conv2d: 3x3, stride 1, padding 1, bias, float32, NHWC, batch 8 (CNN U-Net encoder at 64x64)");
    std::vector<Row> rows;
    std::string torch_input;
    bool ok = true;
    ok &= run<64, 56, 56>("e1 64x64x56->56", 8, runs, rows, torch_input);
    ok &= run<32, 112, 112>("e2 32x32x112->112", 8, runs, rows, torch_input);
    ok &= run<16, 224, 224>("e3 16x16x224->224", 8, runs, rows, torch_input);
    ok &= run<8, 448, 448>("e4 8x8x448->448", 8, runs, rows, torch_input);
    ok &= run<4, 896, 896>("e5 4x4x896->896", 8, runs, rows, torch_input);
    // The CPU preset (Base 16, Decision 2), where the channel counts are small: the first conv sees
    // the RGB image, and the 64x64 levels have 16 output channels.
    ok &= run<64, 3, 16>("c1 64x64x3->16", 8, runs, rows, torch_input);
    ok &= run<64, 16, 16>("c1b 64x64x16->16", 8, runs, rows, torch_input);
    ok &= run<32, 32, 32>("c2 32x32x32->32", 8, runs, rows, torch_input);
    ok &= run<16, 64, 64>("c3 16x16x64->64", 8, runs, rows, torch_input);
    ok &= run<8, 128, 128>("c4 8x8x128->128", 8, runs, rows, torch_input);
    ok &= run<4, 256, 256>("c5 4x4x256->256", 8, runs, rows, torch_input);
    if (!ok) return 1;

    // PyTorch, same shapes, each thread count.
    struct TorchTimes {
        double fwd, fb, fwd_cpu, fb_cpu;
    };
    std::map<std::pair<std::string, std::size_t>, TorchTimes> torch_times;
    std::map<std::pair<std::string, std::size_t>, std::string> torch_layout;
    const std::string input_file = "/tmp/parallax_conv2d_bench_shapes.txt";
    if (FILE* f = std::fopen(input_file.c_str(), "w")) {
        std::fputs(torch_input.c_str(), f);
        std::fclose(f);
    }
    std::string script = __FILE__;  // the script sits next to this source file
    script = script.substr(0, script.find_last_of('/') + 1) + "conv2d_torch.py";
    for (std::size_t threads : {1u, 2u}) {
        const std::string cmd = "env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 " + script +
                                " " + std::to_string(threads) + " " + std::to_string(runs) + " < " + input_file + " 2>/dev/null";
        if (FILE* p = popen(cmd.c_str(), "r")) {
            char name[256], layout[16];
            double a, b, c, d;
            while (std::fscanf(p, "%255s %lf %lf %lf %lf %15s", name, &a, &b, &c, &d, layout) == 6) {
                torch_times[{name, threads}] = {a, b, c, d};
                torch_layout[{name, threads}] = layout;
            }
            pclose(p);
        }
    }
    if (torch_times.empty()) std::printf("# PyTorch: not available (/usr/bin/python3 with python3-torch)\n");

    const double peak[3] = {NAN, bench::peak_gflops(1), bench::peak_gflops(2)};
    std::printf("# FP32 FMA peak: %.0f GFLOP/s (1 thread), %.0f (2 threads); %%pk = parallax's column before it as %% of it\n", peak[1], peak[2]);
    std::printf("%-20s %3s %5s %8s | %8s %5s %8s %6s | %8s %5s %8s %6s | %s\n", "shape (HxWxC->Out)", "thr", "clock", "naive", "px fwd", "%pk",
                "pt fwd", "px/pt", "px f+b", "%pk", "pt f+b", "px/pt", "pt layout");
    for (const auto& r : rows) {
        auto it = torch_times.find({r.name.substr(0, r.name.find(' ')), r.threads});
        const bool found = it != torch_times.end();
        const double pt_f = !found ? NAN : r.cpu_clock ? it->second.fwd_cpu : it->second.fwd;
        const double pt_fb = !found ? NAN : r.cpu_clock ? it->second.fb_cpu : it->second.fb;
        const std::string lay = it == torch_times.end() ? "-" : torch_layout[it->first];
        const double g = 1e-9;
        const double pk = peak[std::min<std::size_t>(r.threads, 2)] / 100;
        std::printf("%-20s %3zu %5s %8.2f | %8.1f %5.1f %8.1f %6.2f | %8.1f %5.1f %8.1f %6.2f | %s\n", r.name.c_str(), r.threads,
                    r.cpu_clock ? "cpu" : "wall", r.flop / r.naive * g, r.flop / r.fwd * g, r.flop / r.fwd * g / pk, r.flop / pt_f * g,
                    pt_f / r.fwd, 3 * r.flop / r.fwdbwd * g, 3 * r.flop / r.fwdbwd * g / pk, 3 * r.flop / pt_fb * g, pt_fb / r.fwdbwd,
                    lay.c_str());
    }
    std::printf("# GFLOP/s; forward+backward counted as 3x the forward FLOPs; px/pt > 1 means parallax is faster;\n"
                "# naive: one image, CPU clock, scaled to the batch; clock cpu = process CPU time (1 thread only)\n");
    return 0;
}
