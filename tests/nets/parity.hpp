// Shared by the view-synthesis parity tests: run a parallax net on the golden files that
// scripts/make_golden_nets.py writes from its PyTorch reference, and compare.
//   nets_<name>_weights.safetensors: the state_dict, loaded as a thesis checkpoint is (non-strict);
//   nets_<name>_io.safetensors: input, eval/train outputs for both directions, dy, grad.*, after.*.
// Outputs must match to 1e-4 relative per element, gradients to 1e-3 of each tensor's largest entry
// (plus 1e-6 of the net's largest gradient, for tensors whose exact gradient is 0).
#pragma once

#include "parallax/autodiff/param.hpp"
#include "parallax/core/context.hpp"
#include "parallax/io/safetensors.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace parity {

inline std::filesystem::path data(const std::string& file) { return std::filesystem::path(PARALLAX_TEST_DATA_DIR) / file; }

inline bool ends_with(const std::string& s, const std::string& tail)
{
    return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// A tensor of the io file as a batch of S.
template <class S, class V = float>
parallax::Tensor<S, V> tensor(const parallax::io::SafeTensors& st, const std::string& name)
{
    const auto it = st.tensors.find(name);
    REQUIRE_MESSAGE(it != st.tensors.end(), name);
    const auto v = it->second.values<V>("golden", name);
    REQUIRE(v.size() % S::size == 0);
    parallax::Tensor<S, V> t(v.size() / S::size);
    std::copy(v.begin(), v.end(), t.data());
    return t;
}

// The tensors named prefix + X, renamed X: a state_dict of gradients or running statistics that
// loads into a second net through the same OIHW -> OHWI rule as the weights.
inline parallax::io::SafeTensors strip(const parallax::io::SafeTensors& st, const std::string& prefix)
{
    parallax::io::SafeTensors out;
    for (const auto& [name, t] : st.tensors)
        if (name.rfind(prefix, 0) == 0) out.tensors.emplace(name.substr(prefix.size()), t);
    return out;
}

// What "matches" means: float nets against the float64 reference, or double nets (which expose
// the reference's float32 storage only).
struct Tolerance {
    double output = 1e-4;  // per element, relative
    double grad = 1e-3;    // of the tensor's largest entry
    double floor = 1e-6;   // of the net's largest gradient
};

template <class A, class B>
double check_outputs(const A& got, const B& want, const std::string& what, double tol)
{
    REQUIRE(got.size() == want.size());
    double worst = 0;
    std::size_t at = 0;
    for (std::size_t i = 0; i < got.size(); ++i) {
        const double err = std::abs(double(got[i]) - double(want[i])) / (std::abs(double(want[i])) + 1e-6);
        if (err > worst) worst = err, at = i;
    }
    INFO(what << ": worst relative error " << worst << " at " << at << " (" << got[at] << " vs " << want[at] << ")");
    CHECK(worst < tol);
    if (std::getenv("PARALLAX_PARITY_VERBOSE")) MESSAGE(what << " " << worst);
    return worst;
}

// Tensors of two nets visited in lockstep: f(name, a, b).
template <class Net, class Get, class F>
void zip_parameters(Net& a, Net& b, Get&& get_a, F&& f)
{
    using V = typename Net::value_type;
    std::vector<std::pair<std::string, const V*>> bs;
    std::vector<std::size_t> sizes;
    b.visit_parameters([&](std::string_view n, auto& p) { bs.emplace_back(std::string(n), p.value.data()); });
    std::size_t i = 0;
    a.visit_parameters([&](std::string_view n, auto& p) {
        REQUIRE(bs[i].first == std::string(n));
        f(bs[i].first, get_a(p), bs[i].second, p.size);
        ++i;
    });
}

template <class Net>
struct Report {
    std::vector<std::string> unexpected;  // names in the weights file the net does not have
    std::size_t grads_checked = 0, grads_absent = 0;
    double output_error = 0;  // worst relative error of an output element
    double grad_error = 0;    // worst max|grad - torch| / max|torch| over the tensors with a non-zero gradient
};

// Parameters the reference never uses (no grad.* entry, e.g. the Swin ED's concat_back_dim) must get a zero gradient.
// `prepare(net)` runs on the net under test before anything else (e.g. to set drop-path rates to 0).
struct NoPrepare {
    template <class Net>
    void operator()(Net&) const {}
};

template <class Net, class Prepare = NoPrepare>
Report<Net> run(const std::string& name, parallax::ThreadPool* pool = nullptr, Tolerance tol = {}, Prepare prepare = {})
{
    using namespace parallax;
    using Image = typename Net::in_shape;
    using V = typename Net::value_type;
    using Out = typename Net::out_shape;
    Report<Net> rep;
    auto net = std::make_unique<Net>();
    prepare(*net);
    const auto weights = io::read_safetensors(data("nets_" + name + "_weights.safetensors"));
    const auto loaded = io::from_safetensors(*net, weights, name, false);
    CHECK(loaded.missing.empty());
    rep.unexpected = loaded.unexpected;
    const auto io_file = io::read_safetensors(data("nets_" + name + "_io.safetensors"));
    const auto x = tensor<Image, V>(io_file, "input");
    Tensor<Out, V> y;
    typename Net::Cache cache;
    for (const char* mode : {"eval", "train"})
        for (int dir = 0; dir < 2; ++dir) {
            Context ctx{std::string(mode) == "train" ? Mode::train : Mode::eval, pool, Rng(0)};
            net->forward(x, V(dir), y, cache, ctx);
            const std::string key = std::string(mode) + ".dir" + std::to_string(dir);
            rep.output_error = std::max(rep.output_error, check_outputs(y, tensor<Out, V>(io_file, key), key, tol.output));
        }

    // Gradients of the L1 loss, from the weights as stored (train forwards moved the BN statistics).
    io::from_safetensors(*net, weights, name, false);
    zero_grad(*net);
    Context train{Mode::train, pool, Rng(0)};
    net->forward(x, V(1), y, cache, train);
    check_outputs(y, tensor<Out, V>(io_file, "train.dir1"), "train.dir1 (gradient pass)", tol.output);
    const auto dy = tensor<Out, V>(io_file, "dy");
    net->backward(x, V(1), y, dy, cache, train);
    auto ref = std::make_unique<Net>();
    const auto grads = strip(io_file, "grad.");
    const auto g = io::from_safetensors(*ref, grads, name + " grad.*", false);
    // A conv bias in front of a train-mode BatchNorm has an exact gradient of 0, which float
    // arithmetic meets only to ~1e-7 of the gradients around it: the floor is relative to the net's largest.
    double global = 0;
    for (const auto& [n, t] : grads.tensors)
        for (float v : t.template values<float>()) global = std::max(global, double(std::abs(v)));
    zip_parameters(*net, *ref, [](auto& p) { return p.grad.data(); },
                   [&](const std::string& n, const V* got, const V* want, std::size_t size) {
                       const bool absent = std::find(g.missing.begin(), g.missing.end(), n) != g.missing.end();
                       double scale = 0, worst = 0;
                       for (std::size_t i = 0; i < size; ++i) scale = std::max(scale, std::abs(double(want[i])));
                       for (std::size_t i = 0; i < size; ++i) worst = std::max(worst, std::abs(double(got[i]) - (absent ? 0.0 : double(want[i]))));
                       INFO(n << std::string(absent ? " (unused by the reference)" : "") << ": max |grad - torch| " << worst << ", max |torch| " << scale);
                       if (absent) {
                           ++rep.grads_absent;
                           CHECK(worst == 0.0);
                       } else {
                           ++rep.grads_checked;
                           CHECK(worst <= tol.grad * scale + tol.floor * global);
                           if (std::getenv("PARALLAX_PARITY_VERBOSE")) MESSAGE(n << " " << worst / scale << " scale " << scale);
                           if (scale > 1e-6 * global) rep.grad_error = std::max(rep.grad_error, worst / scale);
                       }
                   });

    // Running statistics after that one train forward (BN momentum 0.1, unbiased variance).
    const auto after = strip(io_file, "after.");
    if (!after.tensors.empty()) {
        auto moved = std::make_unique<Net>();
        io::from_safetensors(*moved, after, name + " after.*", false);
        std::vector<std::vector<V>> want;
        parallax::visit_buffers(*moved, [&](std::string_view, auto& t) { want.emplace_back(t.begin(), t.end()); });
        std::size_t i = 0;
        parallax::visit_buffers(*net, [&](std::string_view n, auto& t) {
            INFO(std::string(n));
            for (std::size_t k = 0; k < t.size(); ++k) CHECK(double(t[k]) == doctest::Approx(double(want[i][k])).epsilon(tol.output));
            ++i;
        });
    }
    MESSAGE(name << ": worst output error " << rep.output_error << " (relative), worst gradient error " << rep.grad_error
                 << " (of the tensor's largest entry), " << rep.grads_checked << " gradients compared");
    return rep;
}

}  // namespace parity
