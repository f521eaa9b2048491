// bench/swin: one training step (forward, Smooth L1, backward, AdamW) of the Swin nets at 64x64,
// batch 8, CPU preset (embed 32, window 8), broken down per component, against PyTorch 1.13.
//
// The step is timed through the nets' own API. The breakdown replays SwinNet::forward/backward
// layer by layer from the nets' public members (checked bit-equal to net.forward first), and splits
// each Swin stage into LayerNorm / attention / MLP by re-running those sub-layers of its blocks
// alone on the cached activations; "rest" is the residual adds and drop-path. One thread: thread
// CPU time (fair on a loaded machine); more threads: wall time. PyTorch runs
// bench/swin/swin_step_torch.py through /usr/bin/python3 in its fastest configuration here.
// The attention and MLP columns also print their share of the FP32 FMA peak (bench::peak_gflops, on
// the same clock), from their matrix-product FLOPs: per block of L tokens, C channels, N tokens a
// window, forward MLP 16 L C^2, attention 8 L C^2 + 4 L N C; backward twice that.
// Usage: swin_step_bench [threads] [runs]
#include "bench.hpp"

#include "parallax/nets/swin_encoder_decoder.hpp"
#include "parallax/nets/swin_unet.hpp"
#include "parallax/optim/adamw.hpp"
#include "parallax/optim/losses.hpp"

#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

using namespace parallax;

static bool use_cpu_clock = true;
static long minor_faults()
{
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_minflt;
}
static double now()
{
    timespec ts{};
    clock_gettime(use_cpu_clock ? CLOCK_THREAD_CPUTIME_ID : CLOCK_MONOTONIC, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Named buckets, one sample per run; medians at the end.
struct Buckets {
    std::vector<std::string> order;
    std::map<std::string, std::vector<double>> runs;
    std::map<std::string, double> cur;
    template <class F>
    void time(const std::string& name, F&& f)
    {
        const double a = now();
        f();
        cur[name] += now() - a;
    }
    void end_run()
    {
        for (auto& [k, v] : cur) {
            if (!runs.count(k)) order.push_back(k);
            runs[k].push_back(v);
        }
        cur.clear();
    }
    double median(const std::string& k) const
    {
        auto it = runs.find(k);
        if (it == runs.end()) return 0;
        auto v = it->second;
        std::sort(v.begin(), v.end());
        return v[v.size() / 2];
    }
};

// Matrix-product FLOPs of each bucket ("enc0 attn f", ...), for the % of peak columns.
static std::map<std::string, double> flops;

// Sub-layers of every block of a stage, alone, forward ("f") and backward ("b") on the block's cached tensors.
template <class Stage>
void split_stage(Stage& stage, typename Stage::Cache& sc, const std::string& name, Buckets& bk, Context& ctx)
{
    [&]<std::size_t... J>(std::index_sequence<J...>) {
        (
            [&] {
                auto& blk = stage.template get<J>();
                auto& c = std::get<J>(sc.layers);
                using Blk = std::remove_reference_t<decltype(blk)>;
                static thread_local typename decltype(blk.attn)::Cache ac;
                static thread_local typename decltype(blk.norm1)::Cache nc;
                static thread_local typename decltype(blk.mlp.fc1)::Cache f1c;
                static thread_local typename decltype(blk.mlp.fc2)::Cache f2c;
                static thread_local typename decltype(blk.mlp.act)::Cache gc;
                static thread_local Tensor<typename Blk::in_shape> t, dt;
                static thread_local Tensor<typename Blk::Hidden> th, tg;
                static thread_local Tensor<typename Blk::in_shape> dy;  // an incoming gradient (its values do not change the time)
                if (dy.batch() != c.h.batch()) dy.resize(c.h.batch()), dy.fill(1e-3f);
                if (J == 0) {  // per stage: depth identical blocks
                    constexpr double L = double(Blk::in_shape::dim(0) * Blk::in_shape::dim(1)), C = double(Blk::channels);
                    constexpr double N = double(Blk::window * Blk::window), blocks = double(Stage::depth);
                    const double B = double(c.h.batch());
                    flops[name + " attn f"] = blocks * B * (8 * L * C * C + 4 * L * N * C);
                    flops[name + " attn b"] = 2 * flops[name + " attn f"];
                    flops[name + " mlp f"] = blocks * B * 16 * L * C * C;
                    flops[name + " mlp b"] = 2 * flops[name + " mlp f"];
                }
                bk.time(name + " norm f", [&] { blk.norm1.forward(c.h, t, nc, ctx); blk.norm2.forward(c.h, t, nc, ctx); });
                bk.time(name + " norm b", [&] { blk.norm1.backward(c.h, t, dy, dt, nc, ctx); blk.norm2.backward(c.h, t, dy, dt, nc, ctx); });
                bk.time(name + " attn f", [&] { blk.attn.forward(c.n1, t, ac, ctx); });
                bk.time(name + " attn b", [&] { blk.attn.backward(c.n1, t, dy, dt, ac, ctx); });
                bk.time(name + " mlp f", [&] {
                    blk.mlp.fc1.forward(c.n2, th, f1c, ctx);
                    blk.mlp.act.forward(th, tg, gc, ctx);
                    blk.mlp.fc2.forward(tg, t, f2c, ctx);
                });
                bk.time(name + " mlp b", [&] { blk.mlp_backward(dy, dt, c, ctx); });
            }(),
            ...);
    }(std::make_index_sequence<Stage::depth>{});
}

// SwinNet::forward then backward, one timed layer call at a time (same calls, same order).
template <class Net>
void replay(Net& net, const Tensor<Shape<64, 64, 3>>& image, Tensor<Shape<64, 64, 3>>& y, const Tensor<Shape<64, 64, 3>>& dy,
            typename Net::Cache& c, Context& ctx, Buckets& bk)
{
    constexpr bool skips = Net::has_skips;
    auto& z = c.latent;
    bk.time("embed f", [&] { net.patch_embed.forward(image, z.skip1, c.c_embed, ctx); });
    bk.time("enc0 f", [&] { net.stage0.forward(z.skip1, c.s0, c.c_s0, ctx); });
    bk.time("merge0 f", [&] { net.merge0.forward(c.s0, z.skip2, c.c_m0, ctx); });
    bk.time("enc1 f", [&] { net.stage1.forward(z.skip2, c.s1, c.c_s1, ctx); });
    bk.time("merge1 f", [&] { net.merge1.forward(c.s1, z.skip3, c.c_m1, ctx); });
    bk.time("enc2 f", [&] { net.stage2.forward(z.skip3, c.s2, c.c_s2, ctx); });
    bk.time("merge2 f", [&] { net.merge2.forward(c.s2, c.m2, c.c_m2, ctx); });
    bk.time("enc3 f", [&] { net.stage3.forward(c.m2, c.s3, c.c_s3, ctx); });
    bk.time("norm+token f", [&] {
        net.norm.forward(c.s3, z.bottleneck, c.c_norm, ctx);
        if constexpr (skips) z.image = image;
        net.token.forward(z.bottleneck, 0.f, c.t, c.c_token, ctx);
    });
    bk.time("up0 f", [&] { net.up0.forward(c.t, c.u0, c.c_up0, ctx); });
    if constexpr (skips) bk.time("cat f", [&] { net.cat1.forward(c.u0, z.skip3, c.c1, c.c_cat1, ctx); });
    bk.time("dec1 f", [&] { net.dstage1.forward(skips ? c.c1 : c.u0, c.d1, c.c_d1, ctx); });
    bk.time("up1 f", [&] { net.up1.forward(c.d1, c.u1, c.c_up1, ctx); });
    if constexpr (skips) bk.time("cat f", [&] { net.cat2.forward(c.u1, z.skip2, c.c2, c.c_cat2, ctx); });
    bk.time("dec2 f", [&] { net.dstage2.forward(skips ? c.c2 : c.u1, c.d2, c.c_d2, ctx); });
    bk.time("up2 f", [&] { net.up2.forward(c.d2, c.u2, c.c_up2, ctx); });
    if constexpr (skips) bk.time("cat f", [&] { net.cat3.forward(c.u2, z.skip1, c.c3, c.c_cat3, ctx); });
    bk.time("dec3 f", [&] { net.dstage3.forward(skips ? c.c3 : c.u2, c.d3, c.c_d3, ctx); });
    bk.time("head f", [&] {
        net.norm_up.forward(c.d3, c.n0, c.c_norm_up, ctx);
        net.final_expand.forward(c.n0, c.f, c.c_final, ctx);
        net.output.forward(c.f, c.o, c.c_output, ctx);
        if constexpr (skips) {
            net.raw_skip.forward(c.o, z.image, c.j, ctx);
            net.up_linear.forward(c.j, c.l, c.c_up_linear, ctx);
            net.sigmoid.forward(c.l, y, c.c_sigmoid, ctx);
        } else {
            net.sigmoid.forward(c.o, y, c.c_sigmoid, ctx);
        }
    });
    // backward
    bk.time("head b", [&] {
        if constexpr (skips) {
            net.sigmoid.backward(c.l, y, dy, c.dl, c.c_sigmoid, ctx);
            net.up_linear.backward(c.j, c.l, c.dl, c.dj, c.c_up_linear, ctx);
            net.raw_skip.backward(c.dj, c.dout, c.draw, ctx);
        } else {
            net.sigmoid.backward(c.o, y, dy, c.dout, c.c_sigmoid, ctx);
        }
        net.output.backward(c.f, c.o, c.dout, c.df, c.c_output, ctx);
        net.final_expand.backward(c.n0, c.f, c.df, c.dn0, c.c_final, ctx);
        net.norm_up.backward(c.d3, c.n0, c.dn0, c.dd3, c.c_norm_up, ctx);
    });
    if constexpr (skips) {
        bk.time("dec3 b", [&] { net.dstage3.backward(c.c3, c.d3, c.dd3, c.dc3, c.c_d3, ctx); });
        bk.time("cat b", [&] { net.cat3.backward(c.c3, c.dc3, c.du2, c.dskip1, c.c_cat3, ctx); });
    } else {
        bk.time("dec3 b", [&] { net.dstage3.backward(c.u2, c.d3, c.dd3, c.du2, c.c_d3, ctx); });
    }
    bk.time("up2 b", [&] { net.up2.backward(c.d2, c.u2, c.du2, c.dd2, c.c_up2, ctx); });
    if constexpr (skips) {
        bk.time("dec2 b", [&] { net.dstage2.backward(c.c2, c.d2, c.dd2, c.dc2, c.c_d2, ctx); });
        bk.time("cat b", [&] { net.cat2.backward(c.c2, c.dc2, c.du1, c.dskip2, c.c_cat2, ctx); });
    } else {
        bk.time("dec2 b", [&] { net.dstage2.backward(c.u1, c.d2, c.dd2, c.du1, c.c_d2, ctx); });
    }
    bk.time("up1 b", [&] { net.up1.backward(c.d1, c.u1, c.du1, c.dd1, c.c_up1, ctx); });
    if constexpr (skips) {
        bk.time("dec1 b", [&] { net.dstage1.backward(c.c1, c.d1, c.dd1, c.dc1, c.c_d1, ctx); });
        bk.time("cat b", [&] { net.cat1.backward(c.c1, c.dc1, c.du0, c.dskip3, c.c_cat1, ctx); });
    } else {
        bk.time("dec1 b", [&] { net.dstage1.backward(c.u0, c.d1, c.dd1, c.du0, c.c_d1, ctx); });
    }
    bk.time("up0 b", [&] { net.up0.backward(c.t, c.u0, c.du0, c.dt, c.c_up0, ctx); });
    bk.time("norm+token b", [&] {
        net.token.backward(z.bottleneck, c.t, c.dt, c.db, c.c_token, ctx);
        net.norm.backward(c.s3, z.bottleneck, c.db, c.ds3, c.c_norm, ctx);
    });
    bk.time("enc3 b", [&] { net.stage3.backward(c.m2, c.s3, c.ds3, c.dm2, c.c_s3, ctx); });
    bk.time("merge2 b", [&] { net.merge2.backward(c.s2, c.m2, c.dm2, c.ds2, c.c_m2, ctx); });
    bk.time("enc2 b", [&] { net.stage2.backward(z.skip3, c.s2, c.ds2, c.dm1, c.c_s2, ctx); });
    if constexpr (skips) bk.time("cat b", [&] { kernels::add(c.dm1.data(), c.dskip3.data(), c.dm1.data(), c.dm1.size()); });
    bk.time("merge1 b", [&] { net.merge1.backward(c.s1, z.skip3, c.dm1, c.ds1, c.c_m1, ctx); });
    bk.time("enc1 b", [&] { net.stage1.backward(z.skip2, c.s1, c.ds1, c.dm0, c.c_s1, ctx); });
    if constexpr (skips) bk.time("cat b", [&] { kernels::add(c.dm0.data(), c.dskip2.data(), c.dm0.data(), c.dm0.size()); });
    bk.time("merge0 b", [&] { net.merge0.backward(c.s0, z.skip2, c.dm0, c.ds0, c.c_m0, ctx); });
    bk.time("enc0 b", [&] { net.stage0.backward(z.skip1, c.s0, c.ds0, c.de0, c.c_s0, ctx); });
    if constexpr (skips) bk.time("cat b", [&] { kernels::add(c.de0.data(), c.dskip1.data(), c.de0.data(), c.de0.size()); });
    bk.time("embed b", [&] { net.patch_embed.backward(image, z.skip1, c.de0, c.dimage, c.c_embed, ctx); });
}

struct Result {
    std::string name;
    double fwd, bwd, opt, step;
};

template <class Net>
Result run(const char* name, std::size_t batch, ThreadPool& pool, int runs, double peak)
{
    using Img = Tensor<Shape<64, 64, 3>>;
    auto net = std::make_unique<Net>();
    Rng rng(1);
    net->init(rng);
    Img x(batch), target(batch), y, y2, dy;
    fill_uniform(x, rng, 0.f, 1.f);
    fill_uniform(target, rng, 0.f, 1.f);
    auto cache = std::make_unique<typename Net::Cache>();
    optim::AdamW opt(*net, {.lr = 5e-4, .weight_decay = 0.05}, {}, &pool);
    Context ctx{Mode::train, &pool, Rng(7)};

    // The replay must be the net: same output bits from the same Rng stream.
    Buckets scratch;
    net->forward(x, 0.f, y, *cache, ctx);
    optim::smooth_l1_loss(y, target, dy, 1.0);
    ctx.calls = 0;
    net->forward(x, 0.f, y, *cache, ctx);
    ctx.calls = 0;
    replay(*net, x, y2, dy, *cache, ctx, scratch);
    std::size_t bad = 0;
    for (std::size_t i = 0; i < y.size(); ++i) bad += y[i] != y2[i];
    if (bad) std::printf("# %s: the replay differs from net.forward in %zu outputs: breakdown is not the net's\n", name, bad);

    // The step through the net's API.
    std::vector<double> tf, tb, to, ts;
    long faults = 0;
    for (int r = 0; r < runs + 1; ++r) {
        if (r == 1) faults = minor_faults();
        const double t0 = now();
        net->forward(x, 0.f, y, *cache, ctx);
        optim::smooth_l1_loss(y, target, dy, 1.0);
        const double t1 = now();
        opt.zero_grad();
        net->backward(x, 0.f, y, dy, *cache, ctx);
        const double t2 = now();
        opt.step();
        const double t3 = now();
        if (r == 0) continue;  // warm-up
        tf.push_back(t1 - t0), tb.push_back(t2 - t1), to.push_back(t3 - t2), ts.push_back(t3 - t0);
    }
    faults = minor_faults() - faults;
    auto med = [](std::vector<double> v) { std::sort(v.begin(), v.end()); return v[v.size() / 2]; };
    Result res{name, med(tf), med(tb), med(to), med(ts)};

    // The breakdown.
    Buckets bk;
    for (int r = 0; r < runs + 1; ++r) {
        replay(*net, x, y, dy, *cache, ctx, bk);
        split_stage(net->stage0, cache->c_s0, "enc0", bk, ctx);
        split_stage(net->stage1, cache->c_s1, "enc1", bk, ctx);
        split_stage(net->stage2, cache->c_s2, "enc2", bk, ctx);
        split_stage(net->stage3, cache->c_s3, "enc3", bk, ctx);
        split_stage(net->dstage1, cache->c_d1, "dec1", bk, ctx);
        split_stage(net->dstage2, cache->c_d2, "dec2", bk, ctx);
        split_stage(net->dstage3, cache->c_d3, "dec3", bk, ctx);
        if (r == 0) bk.cur.clear();
        else bk.end_run();
    }
    std::printf("\n## %s, batch %zu: step %.1f ms (forward+loss %.1f, backward %.1f, AdamW %.1f); %.0f page faults per step\n", name,
                batch, 1e3 * res.step, 1e3 * res.fwd, 1e3 * res.bwd, 1e3 * res.opt, double(faults) / runs);
    std::printf("%-14s %8s %8s | %8s %8s %8s %8s | %s (ms; stage split: forward / backward)\n", "component", "fwd", "bwd", "norm", "attn", "mlp",
                "rest", "%pk attn f/b, mlp f/b");
    double mm_flops = 0, mm_seconds = 0;
    auto pct = [&](const std::string& k) {
        mm_flops += flops.at(k), mm_seconds += bk.median(k);
        return 100.0 * flops.at(k) / bk.median(k) * 1e-9 / peak;
    };
    double total_f = 0, total_b = 0;
    for (const char* comp : {"embed", "enc0", "merge0", "enc1", "merge1", "enc2", "merge2", "enc3", "norm+token", "up0", "cat",
                             "dec1", "up1", "dec2", "up2", "dec3", "head"}) {
        const std::string c = comp;
        if (!bk.runs.count(c + " f")) continue;
        const double f = bk.median(c + " f"), b = bk.median(c + " b");
        total_f += f, total_b += b;
        std::printf("%-14s %8.2f %8.2f", comp, 1e3 * f, 1e3 * b);
        if (bk.runs.count(c + " attn f")) {
            const double nf = bk.median(c + " norm f"), nb = bk.median(c + " norm b"), af = bk.median(c + " attn f"),
                         ab = bk.median(c + " attn b"), mf = bk.median(c + " mlp f"), mb = bk.median(c + " mlp b");
            std::printf(" | %4.1f/%4.1f %4.1f/%4.1f %4.1f/%4.1f %4.1f/%4.1f", 1e3 * nf, 1e3 * nb, 1e3 * af, 1e3 * ab, 1e3 * mf,
                        1e3 * mb, 1e3 * (f - nf - af - mf), 1e3 * (b - nb - ab - mb));
            const double paf = pct(c + " attn f"), pab = pct(c + " attn b"), pmf = pct(c + " mlp f"), pmb = pct(c + " mlp b");
            std::printf(" | %3.0f/%3.0f %3.0f/%3.0f", paf, pab, pmf, pmb);
        }
        std::printf("\n");
    }
    std::printf("%-14s %8.2f %8.2f\n", "sum", 1e3 * total_f, 1e3 * total_b);
    std::printf("attention + MLP of every block: %.2f GFLOP in %.1f ms = %.1f GFLOP/s, %.0f %% of peak; the whole step at that FLOP count: %.0f %%\n",
                mm_flops * 1e-9, 1e3 * mm_seconds, mm_flops / mm_seconds * 1e-9, 100.0 * mm_flops / mm_seconds * 1e-9 / peak,
                100.0 * mm_flops / res.step * 1e-9 / peak);
    return res;
}

int main(int argc, char** argv)
{
    bench::help(argc, argv, "swin_step_bench: one training step of the Swin nets at 64x64, batch 8, CPU preset, broken down per component, against PyTorch 1.13.\nusage: swin_step_bench [threads] [runs]\n");
    const std::size_t threads = argc > 1 ? std::stoul(argv[1]) : 1;
    const int runs = argc > 2 ? std::stoi(argv[2]) : 5;
    use_cpu_clock = threads == 1;
    bench::print_machine("swin: training step of the Swin nets (CPU preset, 64x64, window 8, batch 8), float32");
    std::printf("# threads: %zu, median of %d runs, %s\n", threads, runs, use_cpu_clock ? "thread CPU time" : "wall time");
    const double peak = bench::peak_gflops(unsigned(threads));
    std::printf("# FP32 FMA peak, measured now: %.1f GFLOP/s on %zu thread(s) (bench::peak_gflops); %%pk = the share of it\n", peak, threads);
    ThreadPool pool(threads);
    std::vector<Result> rs;
    rs.push_back(run<SwinUNetCpu<Shape<64, 64, 3>>>("unet-64x64-e32-w8-b8", 8, pool, runs, peak));
    rs.push_back(run<SwinEncoderDecoderCpu<Shape<64, 64, 3>>>("ed-64x64-e32-w8-b8", 8, pool, runs, peak));

    std::string script = __FILE__;
    script = script.substr(0, script.find_last_of('/') + 1) + "swin_step_torch.py";
    const std::string cmd = "env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE "
                            "GLIBC_TUNABLES=glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=68719476736 "
                            "OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 " + script + " " + std::to_string(threads) + " " +
                            std::to_string(runs) + " 'unet 64 64 32 8 8' 'ed 64 64 32 8 8' 2>/dev/null";
    std::map<std::string, std::vector<double>> pt;
    if (FILE* p = popen(cmd.c_str(), "r")) {
        char line[512], nm[128];
        double a, b, c, d;
        while (std::fgets(line, sizeof line, p))
            if (std::sscanf(line, "%127s %lf %lf %lf %lf", nm, &a, &b, &c, &d) == 5) pt[nm] = {a, b, c, d};
        pclose(p);
    }
    std::printf("\n%-22s %9s %9s %9s %9s | %9s %9s %9s %9s | %6s\n", "net (ms)", "px fwd", "px bwd", "px opt", "px step", "pt fwd",
                "pt bwd", "pt opt", "pt step", "pt/px");
    for (const auto& r : rs) {
        auto it = pt.find(r.name);
        const std::vector<double> q = it == pt.end() ? std::vector<double>(4, NAN) : it->second;
        std::printf("%-22s %9.1f %9.1f %9.1f %9.1f | %9.1f %9.1f %9.1f %9.1f | %6.2f\n", r.name.c_str(), 1e3 * r.fwd, 1e3 * r.bwd,
                    1e3 * r.opt, 1e3 * r.step, 1e3 * q[0], 1e3 * q[1], 1e3 * q[2], 1e3 * q[3], q[3] / r.step);
    }
    if (pt.empty()) std::printf("# PyTorch: not available (/usr/bin/python3 with python3-torch)\n");
    std::printf("# pt/px > 1 means parallax is faster; pt opt is the faster of torch's AdamW loops (foreach or not)\n");
    return 0;
}
