// parallax/autodiff/grad_check.hpp: finite-difference check of a layer's backward pass.
//
// The loss is sum(y * r) for a fixed random r, so d loss / d y = r. backward() gives the analytic
// gradients of the input and of every parameter; central differences (f(v+eps) - f(v-eps)) / 2eps
// give the numeric ones, on every element of small tensors and on `probes` random elements of
// large ones. Use T = double: in float, rounding noise swamps the differences. The context is
// copied for every evaluation, so stochastic layers (dropout) see the same noise each time.
//   auto report = parallax::grad_check(layer, x, ctx);
//   CHECK(report.max_error < 1e-6);
#pragma once

#include "parallax/autodiff/param.hpp"
#include "parallax/core/context.hpp"
#include "parallax/core/random.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace parallax {

struct GradCheckReport {
    double max_error = 0;   // max over checked elements of |analytic - numeric| / max(1, |analytic|, |numeric|)
    std::string worst;      // "input[12]" or "weight[3]": where max_error was found
    std::size_t checked = 0;
};

namespace detail {
inline std::vector<std::size_t> probe_indices(std::size_t n, std::size_t probes, Rng& rng)
{
    std::vector<std::size_t> idx;
    if (n <= probes) {
        for (std::size_t i = 0; i < n; ++i) idx.push_back(i);
    } else {
        for (std::size_t i = 0; i < probes; ++i) idx.push_back(rng.below(n));
    }
    return idx;
}
}  // namespace detail

template <class L>
GradCheckReport grad_check(L& layer, const Tensor<typename L::in_shape, typename L::value_type>& x,
                           const Context& ctx, double eps = 1e-6, std::size_t probes = 48, std::uint64_t seed = 7)
{
    using T = typename L::value_type;
    using In = Tensor<typename L::in_shape, T>;
    using Out = Tensor<typename L::out_shape, T>;
    Rng rng(seed);
    Out r(x.batch());
    fill_uniform(r, rng, T(-1), T(1));

    auto loss = [&](const In& input) {
        typename L::Cache cache{};
        Out y;
        Context c = ctx;
        layer.forward(input, y, cache, c);
        double s = 0;
        for (std::size_t i = 0; i < y.size(); ++i) s += double(y[i]) * double(r[i]);
        return s;
    };

    zero_grad(layer);
    typename L::Cache cache{};
    Out y;
    In dx;
    {
        Context c = ctx;
        layer.forward(x, y, cache, c);
    }
    {
        Context c = ctx;
        layer.backward(x, y, r, dx, cache, c);
    }

    GradCheckReport report;
    auto compare = [&](double analytic, double numeric, std::string_view what, std::size_t i) {
        const double err = std::abs(analytic - numeric) / std::max({1.0, std::abs(analytic), std::abs(numeric)});
        ++report.checked;
        if (err >= report.max_error) {
            report.max_error = err;
            report.worst = std::string(what) + "[" + std::to_string(i) + "]";
        }
    };

    In xp = x;
    for (std::size_t i : detail::probe_indices(x.size(), probes, rng)) {
        const T v = xp[i];
        xp[i] = T(v + eps);
        const double fp = loss(xp);
        xp[i] = T(v - eps);
        const double fm = loss(xp);
        xp[i] = v;
        compare(double(dx[i]), (fp - fm) / (2 * eps), "input", i);
    }
    layer.visit_parameters([&](std::string_view name, auto& p) {
        const std::string pname(name);
        for (std::size_t i : detail::probe_indices(p.size, probes, rng)) {
            const T v = p.value[i];
            p.value[i] = T(v + eps);
            const double fp = loss(x);
            p.value[i] = T(v - eps);
            const double fm = loss(x);
            p.value[i] = v;
            compare(double(p.grad[i]), (fp - fm) / (2 * eps), pname, i);
        }
    });
    return report;
}

}  // namespace parallax
