// bench/attention: shifted-window attention (qkv, attention, proj) at every stage shape of the Swin
// nets, forward and forward+backward, for a naive loop, parallax and PyTorch, in GFLOP/s.
//
// PyTorch runs in the same program through bench/attention/attention_torch.py (Debian's
// /usr/bin/python3 with python3-torch), in its fastest configuration here: OpenBLAS CPU detection
// free, malloc without trimming, passive OpenMP waits. With one thread both sides are timed on the
// thread CPU clock (fair on a loaded machine), otherwise on the wall clock.
// Usage: attention_bench [threads] [runs]
#include "bench.hpp"

#include "parallax/layers/window_attention.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

using namespace parallax;

static bool use_cpu_clock = true;
static double now()
{
    timespec ts{};
    clock_gettime(use_cpu_clock ? CLOCK_THREAD_CPUTIME_ID : CLOCK_MONOTONIC, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}
template <class F>
double median_seconds(int runs, F&& f)
{
    f();
    std::vector<double> t;
    for (int i = 0; i < runs; ++i) {
        const double a = now();
        f();
        t.push_back(now() - a);
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

struct Row {
    std::string name;
    double flop = 0, naive = NAN, fwd = NAN, fwdbwd = NAN;
};

// Scalar loops over the same math (float), the bar a fused kernel must clear by a wide margin.
template <class L>
void naive_forward(const L& l, const Tensor<typename L::in_shape>& x, std::vector<float>& out)
{
    constexpr std::size_t H = L::height, W = L::width, C = L::channels, ws = L::window, s = L::shift, nh = L::heads, d = C / nh;
    std::vector<float> qkv(H * W * 3 * C), att(H * W * C);
    out.resize(x.size());
    for (std::size_t b = 0; b < x.batch(); ++b) {
        const float* xs = x.sample(b);
        for (std::size_t t = 0; t < H * W; ++t)
            for (std::size_t o = 0; o < 3 * C; ++o) {
                float acc = l.qkv.bias.value[o];
                for (std::size_t i = 0; i < C; ++i) acc += l.qkv.weight.value[o * C + i] * xs[t * C + i];
                qkv[t * 3 * C + o] = acc;
            }
        for (std::size_t w = 0; w < L::windows; ++w)
            for (std::size_t h = 0; h < nh; ++h)
                for (std::size_t i = 0; i < ws * ws; ++i) {
                    const std::size_t ti = l.window_token[w * ws * ws + i];
                    float logits[ws * ws];
                    float mx = -1e30f, sum = 0;
                    for (std::size_t j = 0; j < ws * ws; ++j) {
                        const std::size_t tj = l.window_token[w * ws * ws + j];
                        float dot = 0;
                        for (std::size_t e = 0; e < d; ++e) dot += qkv[ti * 3 * C + h * d + e] * qkv[tj * 3 * C + C + h * d + e];
                        float m = (s > 0 && l.region[w * ws * ws + i] != l.region[w * ws * ws + j]) ? -100.f : 0.f;
                        logits[j] = dot / std::sqrt(float(d)) + l.relative_position_bias_table.value[L::bias_index[i * ws * ws + j] * nh + h] + m;
                        mx = std::max(mx, logits[j]);
                    }
                    for (auto& v : logits) sum += (v = std::exp(v - mx));
                    for (std::size_t e = 0; e < d; ++e) {
                        float acc = 0;
                        for (std::size_t j = 0; j < ws * ws; ++j) acc += logits[j] * qkv[std::size_t(l.window_token[w * ws * ws + j]) * 3 * C + 2 * C + h * d + e];
                        att[ti * C + h * d + e] = acc / sum;
                    }
                }
        for (std::size_t t = 0; t < H * W; ++t)
            for (std::size_t o = 0; o < C; ++o) {
                float acc = l.proj.bias.value[o];
                for (std::size_t i = 0; i < C; ++i) acc += l.proj.weight.value[o * C + i] * att[t * C + i];
                out[b * H * W * C + t * C + o] = acc;
            }
    }
}

template <std::size_t H, std::size_t W, std::size_t C, std::size_t Heads, std::size_t Ws, std::size_t Shift>
Row run(const char* name, std::size_t batch, ThreadPool& pool, int runs, std::string& torch_input)
{
    using L = WindowAttentionLayer<Shape<H, W, C>, Heads, Ws, Shift, float>;
    Rng rng(1);
    L layer;
    layer.init(rng);
    Tensor<Shape<H, W, C>> x(batch), y, dy(batch), dx;
    fill_normal(x, rng, 0.f, 1.f);
    fill_normal(dy, rng, 0.f, 1.f);
    typename L::Cache cache;
    Context ctx{Mode::train, &pool};
    Row r;
    r.name = name;
    constexpr double L_ = double(H * W), N = double(L::window_tokens);
    r.flop = double(batch) * (2 * L_ * C * 3 * C + 4 * L_ * N * C + 2 * L_ * C * C);
    // Check against the naive loop before timing.
    std::vector<float> ref;
    const double t0 = now();
    naive_forward(layer, x, ref);
    r.naive = now() - t0;
    layer.forward(x, y, cache, ctx);
    double err = 0;
    for (std::size_t i = 0; i < y.size(); ++i) err = std::max(err, double(std::abs(y[i] - ref[i])));
    if (err > 1e-3) std::printf("%s: parallax disagrees with the naive loop (max error %g)\n", name, err);
    r.fwd = median_seconds(runs, [&] { layer.forward(x, y, cache, ctx); });
    r.fwdbwd = median_seconds(runs, [&] {
        layer.forward(x, y, cache, ctx);
        layer.backward(x, y, dy, dx, cache, ctx);
    });
    torch_input += std::string(name) + " " + std::to_string(H) + " " + std::to_string(W) + " " + std::to_string(C) + " " +
                   std::to_string(Heads) + " " + std::to_string(L::window) + " " + std::to_string(L::shift) + " " +
                   std::to_string(batch) + "\n";
    return r;
}

int main(int argc, char** argv)
{
    bench::help(argc, argv, "attention_bench: shifted-window attention (qkv, attention, proj) at every stage shape of the Swin nets, forward and forward+backward, for a naive loop, parallax and PyTorch, in GFLOP/s.\nusage: attention_bench [threads] [runs]\n");
    const std::size_t threads = argc > 1 ? std::stoul(argv[1]) : 1;
    const int runs = argc > 2 ? std::stoi(argv[2]) : 5;
    use_cpu_clock = threads == 1;
    bench::print_machine("attention: Swin (shifted) window attention incl. qkv and proj, float32");
    std::printf("# threads: %zu, median of %d runs on the %s; naive = one run of scalar loops, forward only\n", threads, runs,
                use_cpu_clock ? "thread CPU clock" : "wall clock");
    ThreadPool pool(threads);
    std::string torch_input;
    std::vector<Row> rows;
    // 64x64 input, patch 2, window 8 (Decision 8), batch 8: the RL resolution.
    rows.push_back(run<32, 32, 96, 3, 8, 4>("64px-w8 s0 32x32x96", 8, pool, runs, torch_input));
    rows.push_back(run<16, 16, 192, 6, 8, 4>("64px-w8 s1 16x16x192", 8, pool, runs, torch_input));
    rows.push_back(run<8, 8, 384, 12, 8, 4>("64px-w8 s2 8x8x384", 8, pool, runs, torch_input));
    rows.push_back(run<4, 4, 768, 24, 8, 4>("64px-w8 s3 4x4x768", 8, pool, runs, torch_input));
    // 64x64 with window 4.
    rows.push_back(run<32, 32, 96, 3, 4, 2>("64px-w4 s0 32x32x96", 8, pool, runs, torch_input));
    rows.push_back(run<16, 16, 192, 6, 4, 2>("64px-w4 s1 16x16x192", 8, pool, runs, torch_input));
    rows.push_back(run<8, 8, 384, 12, 4, 2>("64px-w4 s2 8x8x384", 8, pool, runs, torch_input));
    // 224x224, window 7 (the simulation config), batch 1.
    rows.push_back(run<112, 112, 96, 3, 7, 3>("224px-w7 s0 112x112x96", 1, pool, runs, torch_input));
    rows.push_back(run<56, 56, 192, 6, 7, 3>("224px-w7 s1 56x56x192", 1, pool, runs, torch_input));
    rows.push_back(run<28, 28, 384, 12, 7, 3>("224px-w7 s2 28x28x384", 1, pool, runs, torch_input));
    rows.push_back(run<14, 14, 768, 24, 7, 3>("224px-w7 s3 14x14x768", 1, pool, runs, torch_input));
    // 128x384, window 8 (the LDI config), batch 1.
    rows.push_back(run<64, 192, 96, 3, 8, 4>("128x384-w8 s0 64x192x96", 1, pool, runs, torch_input));
    rows.push_back(run<32, 96, 192, 6, 8, 4>("128x384-w8 s1 32x96x192", 1, pool, runs, torch_input));
    rows.push_back(run<16, 48, 384, 12, 8, 4>("128x384-w8 s2 16x48x384", 1, pool, runs, torch_input));
    rows.push_back(run<8, 24, 768, 24, 8, 4>("128x384-w8 s3 8x24x768", 1, pool, runs, torch_input));

    // PyTorch, same shapes, same thread count.
    std::map<std::string, std::pair<double, double>> torch_times;
    const std::string input_file = "/tmp/parallax_attention_bench_shapes.txt";
    if (FILE* f = std::fopen(input_file.c_str(), "w")) {
        std::fputs(torch_input.c_str(), f);
        std::fclose(f);
    }
    std::string script = __FILE__;  // the script sits next to this source file
    script = script.substr(0, script.find_last_of('/') + 1) + "attention_torch.py";
    const std::string cmd = "env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "
                            "GLIBC_TUNABLES=glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=68719476736 "
                            "OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 " + script + " " + std::to_string(threads) + " " +
                            std::to_string(runs) + " < " + input_file + " 2>/dev/null";
    if (FILE* p = popen(cmd.c_str(), "r")) {
        double a, b;
        // Names hold spaces: the script echoes them as-is, so read the two numbers at the end of each line.
        char line[512];
        while (std::fgets(line, sizeof line, p)) {
            std::string s(line);
            const auto last = s.find_last_of(' ');
            const auto mid = s.find_last_of(' ', last - 1);
            if (last == std::string::npos || mid == std::string::npos) continue;
            a = std::stod(s.substr(mid + 1, last - mid - 1));
            b = std::stod(s.substr(last + 1));
            torch_times[s.substr(0, mid)] = {a, b};
        }
        pclose(p);
    }
    if (torch_times.empty()) std::printf("# PyTorch: not available (/usr/bin/python3 with python3-torch)\n");

    const double peak = bench::peak_gflops(unsigned(threads));
    std::printf("# FP32 FMA peak, measured now: %.1f GFLOP/s on %zu thread(s) (bench::peak_gflops); %%pk = parallax's share of it\n", peak, threads);
    std::printf("%-26s %9s | %9s %5s %9s %7s | %9s %5s %9s %7s\n", "stage (HxWxC)", "naive", "px fwd", "%pk", "pt fwd", "px/pt", "px f+b", "%pk",
                "pt f+b", "px/pt");
    std::printf("%-26s %9s | %9s %5s %9s %7s | %9s %5s %9s %7s\n", "", "GFLOP/s", "GFLOP/s", "", "GFLOP/s", "", "GFLOP/s", "", "GFLOP/s", "");
    for (const auto& r : rows) {
        auto it = torch_times.find(r.name);
        const double pt_f = it == torch_times.end() ? NAN : it->second.first;
        const double pt_fb = it == torch_times.end() ? NAN : it->second.second;
        const double g = 1e-9, fwd = r.flop / r.fwd * g, fb = 3 * r.flop / r.fwdbwd * g;
        std::printf("%-26s %9.2f | %9.1f %5.0f %9.1f %7.2f | %9.1f %5.0f %9.1f %7.2f\n", r.name.c_str(), r.flop / r.naive * g, fwd,
                    100 * fwd / peak, r.flop / pt_f * g, pt_f / r.fwd, fb, 100 * fb / peak, 3 * r.flop / pt_fb * g, pt_fb / r.fwdbwd);
    }
    std::printf("# forward+backward counted as 3x the forward FLOPs; px/pt > 1 means parallax is faster\n");
    return 0;
}
