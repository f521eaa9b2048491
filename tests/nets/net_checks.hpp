// Shared by the view-synthesis net tests: finite-difference checks of a net's parameter gradients
// (the nets take a direction and return no image gradient, so autodiff/grad_check.hpp does not fit),
// and a count of heap allocations (this header replaces the global operator new of its test program).
#pragma once

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/autodiff/param.hpp"
#include "parallax/core/context.hpp"
#include "parallax/core/random.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <string>
#include <string_view>
#include <vector>

namespace net_checks {

inline std::atomic<long> allocations{0};
inline std::atomic<bool> counting{false};

// Heap allocations made while `f` runs.
template <class F>
long allocations_during(F&& f)
{
    allocations = 0;
    counting = true;
    f();
    counting = false;
    return allocations.load();
}

// loss = sum(y * r) for a fixed random r; central differences on `probes` random elements of
// every parameter whose name is in `which`, against the gradients backward accumulated.
template <class Net>
parallax::GradCheckReport parameter_grad_check(Net& net, const parallax::Tensor<typename Net::in_shape, double>& x,
                                               double direction, parallax::Mode mode, const std::vector<std::string>& which,
                                               std::size_t probes = 6, double eps = 1e-6)
{
    using Out = parallax::Tensor<typename Net::out_shape, double>;
    parallax::Rng rng(7);
    Out r(x.batch());
    parallax::fill_uniform(r, rng, -1.0, 1.0);
    auto loss = [&] {
        typename Net::Cache c;
        Out y;
        parallax::Context ctx{mode, nullptr, parallax::Rng(0)};
        net.forward(x, direction, y, c, ctx);
        double s = 0;
        for (std::size_t i = 0; i < y.size(); ++i) s += y[i] * r[i];
        return s;
    };
    parallax::zero_grad(net);
    {
        typename Net::Cache c;
        Out y;
        parallax::Context ctx{mode, nullptr, parallax::Rng(0)};
        net.forward(x, direction, y, c, ctx);
        net.backward(x, direction, y, r, c, ctx);
    }
    parallax::GradCheckReport rep;
    std::vector<std::string> seen;
    net.visit_parameters([&](std::string_view name, auto& p) {
        if (std::find(which.begin(), which.end(), std::string(name)) == which.end()) return;
        seen.emplace_back(name);
        for (std::size_t i : parallax::detail::probe_indices(p.size, probes, rng)) {
            const double v = p.value[i];
            p.value[i] = v + eps;
            const double fp = loss();
            p.value[i] = v - eps;
            const double fm = loss();
            p.value[i] = v;
            const double numeric = (fp - fm) / (2 * eps), analytic = p.grad[i];
            const double err = std::abs(analytic - numeric) / std::max({1.0, std::abs(analytic), std::abs(numeric)});
            ++rep.checked;
            if (err >= rep.max_error) {
                rep.max_error = err;
                rep.worst = std::string(name) + "[" + std::to_string(i) + "]";
            }
        }
    });
    if (seen.size() != which.size()) rep.worst = "a requested parameter name does not exist";
    if (seen.size() != which.size()) rep.max_error = 1e300;
    return rep;
}

}  // namespace net_checks

// Replaceable global allocation functions, counting while net_checks::counting is set.
void* operator new(std::size_t n)
{
    if (net_checks::counting) ++net_checks::allocations;
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void* operator new(std::size_t n, std::align_val_t a)
{
    if (net_checks::counting) ++net_checks::allocations;
    const std::size_t al = static_cast<std::size_t>(a);
    if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
    throw std::bad_alloc();
}
// Out of line: GCC 12 inlines them and then reports free() on memory from operator new (-Wmismatched-new-delete).
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
