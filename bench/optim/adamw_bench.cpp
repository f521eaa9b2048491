// bench/optim: AdamW.step() (xsimd kernel, blocks over the pool) against the scalar reference loop
// and PyTorch's torch.optim.AdamW (single-tensor and foreach), on parameter sets shaped like the
// nets we train: PPO's 64-64 MLPs, a CPU-preset extractor, and the 27.6M-parameter Swin preset.
//
// The fast path is checked against the scalar reference before timing. PyTorch runs through
// bench/optim/adamw_torch.py (Debian's /usr/bin/python3 with python3-torch) with the same thread count.
// Usage: adamw_bench [threads] [runs]
#include "bench.hpp"

#include "parallax/core/random.hpp"
#include "parallax/optim/adamw.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

using namespace parallax;

namespace {

struct Storage {
    std::vector<std::size_t> sizes;
    std::vector<Tensor<Shape<1>>> values, grads;
    std::vector<std::array<std::size_t, 1>> shapes;
    explicit Storage(std::vector<std::size_t> s) : sizes(std::move(s))
    {
        Rng rng(1);
        for (std::size_t n : sizes) {
            values.emplace_back(n);
            grads.emplace_back(n);
            fill_normal(values.back(), rng, 0.f, 1.f);
            fill_normal(grads.back(), rng, 0.f, 1.f);
            shapes.push_back({n});
        }
    }
    optim::ParamList<float> list()
    {
        optim::ParamList<float> l;
        for (std::size_t i = 0; i < sizes.size(); ++i) {
            std::string name = "p";  // built with += : GCC 12 -O3 warns (-Wrestrict, bug 105329) on "p" + to_string
            name += std::to_string(i);
            l.add_raw(name, values[i].data(), grads[i].data(), sizes[i], shapes[i]);
        }
        return l;
    }
};

// Conv/linear weight + bias pairs of growing width, as a net's state_dict lists them.
std::vector<std::size_t> net_sizes(std::size_t target)
{
    std::vector<std::size_t> s;
    std::size_t total = 0, c = 16;
    while (total < target) {
        s.push_back(c * c * 9);
        s.push_back(c);
        total += c * c * 9 + c;
        c = c * 5 / 4 + 1;
    }
    s[s.size() - 2] -= total - target;  // exactly `target` scalars
    return s;
}

// The reference: the same math, scalar, one parameter after another.
void reference_step(optim::ParamList<float>& l, std::vector<float>& m, std::vector<float>& v, std::uint64_t t)
{
    optim::detail::AdamCoeffs<float> c;
    c.decay = float(1.0 - 1e-3 * 0.05);
    c.bias_correction2_sqrt = float(std::sqrt(1.0 - std::pow(0.999, double(t))));
    c.neg_step_size = float(-(1e-3 / (1.0 - std::pow(0.9, double(t)))));
    for (const auto& p : l)
        optim::detail::adam_update_reference(p.value, p.grad, m.data() + p.offset, v.data() + p.offset, p.size, c);
}

struct Row {
    std::string name;
    std::size_t numel = 0, tensors = 0;
    double fast = NAN, ref = NAN;
    double max_rel_error = 0;
};

Row run(const std::string& name, std::vector<std::size_t> sizes, ThreadPool* pool, int runs, std::string& torch_input,
        std::size_t threads)
{
    Row r;
    r.name = name;
    r.tensors = sizes.size();
    for (auto n : sizes) r.numel += n;
    {
        // Check first: three steps of the fast path against the reference, from the same start.
        Storage a(sizes), b(sizes);
        auto la = a.list(), lb = b.list();
        optim::AdamW<float> opt(la, {.lr = 1e-3, .weight_decay = 0.05}, {}, pool);
        std::vector<float> m(lb.padded_size()), v(lb.padded_size());
        for (std::uint64_t t = 1; t <= 3; ++t) {
            opt.step();
            reference_step(lb, m, v, t);
        }
        for (std::size_t i = 0; i < la.size(); ++i)
            for (std::size_t k = 0; k < la[i].size; ++k)
                r.max_rel_error = std::max(r.max_rel_error, double(std::abs(la[i].value[k] - lb[i].value[k])) /
                                                                (1.0 + std::abs(double(lb[i].value[k]))));
        if (r.max_rel_error > 1e-6) std::printf("# %s: fast path disagrees with the reference (%.3g)\n", name.c_str(), r.max_rel_error);
    }
    Storage s(sizes);
    auto l = s.list();
    optim::AdamW<float> opt(l, {.lr = 1e-3, .weight_decay = 0.05}, {}, pool);
    r.fast = bench::median_seconds_per_call(runs, 0.3, [&] { opt.step(); });
    std::vector<float> m(l.padded_size()), v(l.padded_size());
    std::uint64_t t = 0;
    r.ref = bench::median_seconds_per_call(runs, 0.3, [&] { reference_step(l, m, v, ++t); });
    torch_input += name;
    torch_input += " ";
    torch_input += std::to_string(threads);
    torch_input += " ";
    torch_input += std::to_string(runs);
    for (auto n : sizes) {
        torch_input += " ";
        torch_input += std::to_string(n);
    }
    torch_input += "\n";
    return r;
}

}  // namespace

int main(int argc, char** argv)
{
    bench::help(argc, argv, "adamw_bench: AdamW.step() (xsimd kernel over the pool) against the scalar reference and PyTorch's torch.optim.AdamW, on parameter sets shaped like the nets we train.\nusage: adamw_bench [threads] [runs]\n");
    const std::size_t threads = argc > 1 ? std::stoul(argv[1]) : 1;
    const int runs = argc > 2 ? std::stoi(argv[2]) : 7;
    bench::print_machine("optim: AdamW.step(), float32, lr 1e-3, wd 0.05");
    std::printf("# threads: %zu, median of %d runs; reference = scalar loop of the same math, 1 thread\n", threads, runs);
    ThreadPool pool(threads);
    ThreadPool* p = threads > 1 ? &pool : nullptr;
    std::string torch_input;
    std::vector<Row> rows;
    // PPO (SPEC Decision 18): policy and value MLPs 64-64 on a 64-feature input, 4-D action.
    rows.push_back(run("ppo-mlp", {64 * 64, 64, 64 * 64, 64, 4 * 64, 4, 64 * 64, 64, 64 * 64, 64, 64, 1, 4}, p, runs,
                       torch_input, threads));
    rows.push_back(run("cpu-preset-1.5M", net_sizes(1500000), p, runs, torch_input, threads));
    rows.push_back(run("swin-paper-27.6M", net_sizes(27640089), p, runs, torch_input, threads));

    std::map<std::string, std::pair<double, double>> torch_times;
    const std::string input_file = "/tmp/parallax_adamw_bench_sizes.txt";
    if (FILE* f = std::fopen(input_file.c_str(), "w")) {
        std::fputs(torch_input.c_str(), f);
        std::fclose(f);
    }
    std::string script = __FILE__;
    script = script.substr(0, script.find_last_of('/') + 1);
    script += "adamw_torch.py";
    // PyTorch in its fastest configuration here (as bench/attention): malloc never trims or maps, so its
    // per-step temporaries do not page-fault.
    std::string cmd = "env GLIBC_TUNABLES=glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=68719476736 "
                      "OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 ";
    cmd += script;
    cmd += " < ";
    cmd += input_file;
    cmd += " 2>/dev/null";
    if (FILE* pipe = popen(cmd.c_str(), "r")) {
        char name[256];
        double a, b;
        while (std::fscanf(pipe, "%255s %lf %lf", name, &a, &b) == 3) torch_times[name] = {a, b};
        pclose(pipe);
    }
    if (torch_times.empty()) std::printf("# PyTorch: not available (/usr/bin/python3 with python3-torch)\n");

    std::printf("%-18s %10s %7s | %10s %10s %7s | %10s %10s %8s %8s\n", "params", "numel", "tensors", "px ms", "ref ms",
                "ref/px", "pt ms", "pt-fe ms", "pt/px", "pt-fe/px");
    for (const auto& r : rows) {
        auto it = torch_times.find(r.name);
        const double pt = it == torch_times.end() ? NAN : it->second.first;
        const double fe = it == torch_times.end() ? NAN : it->second.second;
        std::printf("%-18s %10zu %7zu | %10.4f %10.4f %7.2f | %10.4f %10.4f %8.2f %8.2f\n", r.name.c_str(), r.numel, r.tensors,
                    1e3 * r.fast, 1e3 * r.ref, r.ref / r.fast, 1e3 * pt, 1e3 * fe, pt / r.fast, fe / r.fast);
    }
    std::printf("# ratios > 1 mean parallax is faster; pt = torch.optim.AdamW single-tensor, pt-fe = foreach=True\n");
    return 0;
}
