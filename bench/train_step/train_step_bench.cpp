// bench/train_step: one view-synthesis training step (batch 8: forward, Smooth L1, backward, AdamW,
// zero_grad) and inference (batch 1 and 8), for the four nets at 64x64 and 128x384, CPU and paper
// presets, and 224x224 for the paper preset, parallax against the same nets in PyTorch 1.13 CPU (scripts/make_golden_nets.py's references).
//
// Every measurement runs in a fresh process (this program with --one, or train_step_torch.py) so each
// reports its own peak RSS (getrusage) next to its RSS before the net was built. PyTorch runs twice: in
// its fastest configuration here (OpenBLAS CPU detection free, malloc without trimming, passive OpenMP
// waits; set for that command alone) and stock (the environment as is). Same thread count on both sides.
// Speed is also given as % of the FP32 FMA peak (bench::peak_gflops for the thread count), from the
// FLOPs PyTorch's profiler counts in one forward at batch 8 (convolutions and matrix products); a
// training step counts 3x that (the input and the weight gradients each cost about one forward).
//   train_step_bench                     # 1 and 2 threads, every net
//   train_step_bench 1 64x64             # threads, and a filter on the row names
#include "bench.hpp"

#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/nets/cnn_unet.hpp"
#include "parallax/nets/swin_encoder_decoder.hpp"
#include "parallax/nets/swin_unet.hpp"
#include "parallax/vision/view_synthesis_trainer.hpp"

#include <sys/resource.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

using namespace parallax;

long peak_rss_kb()
{
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss;
}

// The child: times one net and prints "train_ms infer1_ms infer8_ms peak_rss_kb base_rss_kb".
template <class Net>
int measure(std::size_t threads, int train_runs, int infer_runs)
{
    using Images = Tensor<typename Net::in_shape>;
    ThreadPool pool(threads);
    const long base = peak_rss_kb();
    auto net = std::make_unique<Net>();
    Rng rng(1);
    net->init(rng);
    vision::ViewSynthesisTrainOptions o;  // the thesis optimiser, schedule and loss; augmentation off, as the torch side
    o.augment.flip = 0, o.augment.jitter = 0;
    auto trainer = std::make_unique<vision::ViewSynthesisTrainer<Net>>(*net, o, 8, 1, &pool);
    Images left(8), right(8), x1(1), y;
    fill_uniform(left, rng, 0.f, 1.f), fill_uniform(right, rng, 0.f, 1.f), fill_uniform(x1, rng, 0.f, 1.f);
    const Images l0 = left, r0 = right;
    double loss = 0;
    const double train = bench::median_seconds(train_runs, [&] {
        left = l0, right = r0;
        loss = trainer->train_step(left, right).loss;
    });
    // Inference as PyTorch's side runs it, after training: the activations of the training step are
    // gone (autograd frees them after backward; here the trainer's cache goes with the trainer).
    trainer.reset();
    typename Net::Cache cache;
    Context ctx{Mode::eval, &pool};
    const double infer1 = bench::median_seconds(infer_runs, [&] { net->forward(x1, 0.f, y, cache, ctx); });
    const double infer8 = bench::median_seconds(infer_runs, [&] { net->forward(left, 0.f, y, cache, ctx); });
    // Sanity before the numbers count: a finite loss and sigmoid outputs in [0, 1] (parity with PyTorch is tests/nets').
    bool ok = std::isfinite(loss);
    for (float v : y) ok &= v >= 0.f && v <= 1.f;
    if (!ok) return std::printf("nan nan nan 0 0\n"), 1;
    std::printf("%.3f %.3f %.3f %ld %ld\n", 1e3 * train, 1e3 * infer1, 1e3 * infer8, peak_rss_kb(), base);
    return 0;
}

template <class Image>
int measure_net(const std::string& net, const std::string& preset, std::size_t threads, int tr, int ir)
{
    const std::string k = net + "/" + preset;
    if (k == "swin_unet/cpu") return measure<SwinUNetCpu<Image>>(threads, tr, ir);
    if (k == "swin_unet/paper") return measure<SwinUNetPaper<Image>>(threads, tr, ir);
    if (k == "swin_ed/cpu") return measure<SwinEncoderDecoderCpu<Image>>(threads, tr, ir);
    if (k == "swin_ed/paper") return measure<SwinEncoderDecoderPaper<Image>>(threads, tr, ir);
    if (k == "cnn_unet/cpu") return measure<CnnUNetCpu<Image>>(threads, tr, ir);
    if (k == "cnn_unet/paper") return measure<CnnUNetPaper<Image>>(threads, tr, ir);
    if (k == "cnn_ed/cpu") return measure<CnnEncoderDecoderCpu<Image>>(threads, tr, ir);
    if (k == "cnn_ed/paper") return measure<CnnEncoderDecoderPaper<Image>>(threads, tr, ir);
    return std::fprintf(stderr, "unknown net %s\n", k.c_str()), 2;
}

// 224x224 (the thesis's view-synthesis size) runs the paper preset only.
template <class Image>
int measure_paper(const std::string& net, std::size_t threads, int tr, int ir)
{
    if (net == "swin_unet") return measure<SwinUNetPaper<Image>>(threads, tr, ir);
    if (net == "swin_ed") return measure<SwinEncoderDecoderPaper<Image>>(threads, tr, ir);
    if (net == "cnn_unet") return measure<CnnUNetPaper<Image>>(threads, tr, ir);
    if (net == "cnn_ed") return measure<CnnEncoderDecoderPaper<Image>>(threads, tr, ir);
    return std::fprintf(stderr, "unknown net %s\n", net.c_str()), 2;
}

struct Times {
    double train = NAN, infer1 = NAN, infer8 = NAN, peak_mb = NAN, base_mb = NAN;
    double fwd8_gflop = NAN;  // PyTorch's side only: its profiler's count
};

Times run_child(const std::string& cmd)
{
    Times t;
    if (FILE* p = popen((cmd + " 2>/dev/null").c_str(), "r")) {
        long peak = 0, base = 0;
        if (std::fscanf(p, "%lf %lf %lf %ld %ld", &t.train, &t.infer1, &t.infer8, &peak, &base) == 5) {
            t.peak_mb = double(peak) / 1024, t.base_mb = double(base) / 1024;
            if (std::fscanf(p, "%lf", &t.fwd8_gflop) != 1) t.fwd8_gflop = NAN;
        } else {
            t = Times{};
        }
        pclose(p);
    }
    return t;
}

std::string load_average()
{
    std::ifstream in("/proc/loadavg");
    std::string a, b, c;
    in >> a >> b >> c;
    return a + " " + b + " " + c;
}

int main(int argc, char** argv)
{
    bench::help(argc, argv, "train_step_bench: one view-synthesis training step and inference for the four nets at 64x64 and 128x384, CPU and paper presets (and 224x224, paper preset), parallax against PyTorch 1.13 CPU.\nusage: train_step_bench                     (1 and 2 threads, every net)\n       train_step_bench 1 64x64            (threads, and a filter on the row names)\n");
    const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();  // popen runs sh: resolve now
    if (argc == 8 && std::string(argv[1]) == "--one") {
        const std::string res = argv[4];
        const std::size_t threads = std::stoul(argv[5]);
        const int tr = std::stoi(argv[6]), ir = std::stoi(argv[7]);
        if (res == "64x64") return measure_net<Shape<64, 64, 3>>(argv[2], argv[3], threads, tr, ir);
        if (res == "128x384") return measure_net<Shape<128, 384, 3>>(argv[2], argv[3], threads, tr, ir);
        if (res == "224x224" && std::string(argv[3]) == "paper") return measure_paper<Shape<224, 224, 3>>(argv[2], threads, tr, ir);
        return 2;
    }
    std::vector<std::size_t> thread_counts{1, 2};
    if (argc > 1) thread_counts = {std::stoul(argv[1])};
    const std::string filter = argc > 2 ? argv[2] : "";
    bench::print_machine("train_step: view-synthesis training step (batch 8) and inference (batch 1, 8), float32, ms");
    std::printf("# load average at start: %s (a shared machine: figures on a loaded one are slower on both sides)\n", load_average().c_str());
    std::string script = __FILE__;
    script = script.substr(0, script.find_last_of('/') + 1) + "train_step_torch.py";
    const std::string fast = "env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "
                             "GLIBC_TUNABLES=glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=68719476736 OMP_WAIT_POLICY=PASSIVE ";
    struct Config {
        const char* net;
        const char* preset;
        const char* res;
        int window, train_runs, infer_runs;
    };
    // The paper preset at 128x384 costs seconds per step: one timed run after the warm-up.
    std::vector<Config> configs;
    for (const char* preset : {"cpu", "paper"})
        for (const char* res : {"64x64", "128x384", "224x224"})
            for (const char* net : {"swin_unet", "swin_ed", "cnn_unet", "cnn_ed"}) {
                const bool big = std::string(res) != "64x64", paper = std::string(preset) == "paper";
                if (std::string(res) == "224x224" && !paper) continue;
                const int window = int(std::string(res) == "224x224" ? SwinUNetPaper<Shape<224, 224, 3>>::window
                                       : big                         ? SwinUNetPaper<Shape<128, 384, 3>>::window
                                                                     : SwinUNetPaper<Shape<64, 64, 3>>::window);
                configs.push_back({net, preset, res, window, big && paper ? 1 : big || paper ? 3 : 5, big && paper ? 2 : 5});
            }
    std::vector<double> peak(thread_counts.size());
    for (std::size_t i = 0; i < thread_counts.size(); ++i) peak[i] = bench::peak_gflops(unsigned(thread_counts[i]));
    for (std::size_t i = 0; i < thread_counts.size(); ++i)
        std::printf("# FP32 FMA peak, %zu thread(s): %.0f GFLOP/s\n", thread_counts[i], peak[i]);
    std::printf("%-26s %3s | %9s %9s %9s %6s | %6s %5s %5s | %8s %8s %6s | %8s %8s %6s %5s %5s | %8s %8s %8s\n", "net", "thr",
                "px train", "pt train", "pt stock", "pt/px", "GFLOP", "px%pk", "pt%pk", "px inf1", "pt inf1", "pt/px", "px inf8", "pt inf8",
                "pt/px", "px%pk", "pt%pk", "px peak", "pt peak", "pt stock");
    for (const auto& c : configs)
        for (std::size_t ti = 0; ti < thread_counts.size(); ++ti) {
            const std::size_t threads = thread_counts[ti];
            const std::string name = std::string(c.net) + " " + c.preset + " " + c.res;
            if (!filter.empty() && name.find(filter) == std::string::npos) continue;
            std::ostringstream args;
            args << c.net << " " << c.preset << " ";
            const std::string hw = std::string(c.res) == "64x64" ? "64 64" : std::string(c.res) == "224x224" ? "224 224" : "128 384";
            const std::string runs = " " + std::to_string(threads) + " " + std::to_string(c.train_runs) + " " + std::to_string(c.infer_runs);
            const Times px = run_child(self + " --one " + args.str() + c.res + runs);
            const std::string torch = "/usr/bin/python3 " + script + " " + args.str() + hw + runs + " " + std::to_string(c.window);
            const Times pt = run_child(fast + torch);
            const Times stock = run_child(torch);
            const double train_gflop = 3 * pt.fwd8_gflop;  // ms below: GFLOP / ms * 1e3 = GFLOP/s
            auto pct = [&](double gflop, double ms) { return 100 * gflop / (ms * 1e-3) / peak[ti]; };
            std::printf("%-26s %3zu | %9.1f %9.1f %9.1f %6.2f | %6.1f %5.1f %5.1f | %8.2f %8.2f %6.2f | %8.2f %8.2f %6.2f %5.1f %5.1f | %6.0fMB "
                        "%6.0fMB %6.0fMB\n",
                        name.c_str(), threads, px.train, pt.train, stock.train, pt.train / px.train, train_gflop, pct(train_gflop, px.train),
                        pct(train_gflop, pt.train), px.infer1, pt.infer1, pt.infer1 / px.infer1, px.infer8, pt.infer8, pt.infer8 / px.infer8,
                        pct(pt.fwd8_gflop, px.infer8), pct(pt.fwd8_gflop, pt.infer8), px.peak_mb, pt.peak_mb, stock.peak_mb);
            std::fflush(stdout);
        }
    std::printf("# pt = PyTorch fastest configuration; pt stock = environment as is (training ms); pt/px > 1: parallax is faster\n");
    std::printf("# GFLOP = one training step (3x the forward at batch 8 that PyTorch's profiler counts); %%pk = %% of the FP32 FMA peak above\n");
    std::printf("# peak = the process's max RSS; before the net was built: parallax ~%.0f MB, PyTorch ~%.0f MB (the interpreter and libtorch)\n",
                run_child(self + " --one cnn_ed cpu 64x64 1 1 1").base_mb, run_child(fast + "/usr/bin/python3 " + script + " cnn_ed cpu 64 64 1 1 1").base_mb);
    std::printf("# load average at the end: %s\n", load_average().c_str());
    return 0;
}
