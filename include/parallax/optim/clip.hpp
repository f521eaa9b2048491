// parallax/optim/clip.hpp: global gradient-norm clipping, torch.nn.utils.clip_grad_norm_ semantics.
//
// total = sqrt(sum of g^2 over every grad); when max_norm / (total + 1e-6) < 1 every grad is scaled
// by that factor. Returns total (before clipping). PPO clips at 0.5 (SPEC Decision 18). The sum runs
// in double over at most 256 fixed blocks, added in order, so the norm is the same for any thread count.
//   parallax::optim::AdamW opt(net);  net.backward(...);
//   double norm = parallax::optim::clip_grad_norm(opt.params(), 0.5);
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/optim/param_list.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

namespace parallax::optim {

namespace detail {
template <class T>
double sum_of_squares(const T* g, std::size_t n)
{
    // Eight independent accumulators: no reassociation is needed to keep the FP units busy.
    double acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8)
        for (std::size_t k = 0; k < 8; ++k) acc[k] += double(g[i + k]) * double(g[i + k]);
    for (; i < n; ++i) acc[0] += double(g[i]) * double(g[i]);
    return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}
}  // namespace detail

// The global 2-norm of every gradient in `params`.
template <class T>
double grad_norm(const ParamList<T>& params, ThreadPool* pool = nullptr)
{
    constexpr std::size_t max_blocks = 256;
    const std::size_t units = (params.padded_size() + ParamList<T>::align - 1) / ParamList<T>::align;
    if (units == 0) return 0.0;
    const std::size_t blocks = std::min(max_blocks, units);
    const std::size_t block = (units + blocks - 1) / blocks * ParamList<T>::align;
    std::array<double, max_blocks> partial{};
    const std::size_t used = (params.padded_size() + block - 1) / block;
    parallel_for(pool, used, [&](std::size_t b0, std::size_t b1) {
        for (std::size_t b = b0; b < b1; ++b)
            params.for_range(b * block, std::min((b + 1) * block, params.padded_size()),
                             [&](std::size_t i, std::size_t lo, std::size_t hi) {
                                 partial[b] += detail::sum_of_squares(params[i].grad + lo, hi - lo);
                             });
    });
    double total = 0;
    for (std::size_t b = 0; b < used; ++b) total += partial[b];
    return std::sqrt(total);
}

// Scales every grad so the global norm is at most max_norm; returns the norm before scaling.
// Allocation-free on a ParamList (an optimizer's `params()`).
template <class T>
double clip_grad_norm(const ParamList<T>& params, double max_norm, ThreadPool* pool = nullptr)
{
    PARALLAX_ASSERT(max_norm >= 0, "parallax::optim::clip_grad_norm: max_norm must be >= 0");
    const double total = grad_norm(params, pool);
    const double coef = max_norm / (total + 1e-6);
    if (coef < 1.0) {
        const T s = T(coef);
        params.parallel_blocks(pool, std::size_t{1} << 15, [&](std::size_t b, std::size_t e) {
            params.for_range(b, e, [&](std::size_t i, std::size_t lo, std::size_t hi) {
                T* g = params[i].grad;
                for (std::size_t k = lo; k < hi; ++k) g[k] *= s;
            });
        });
    }
    return total;
}

// Convenience for one net (builds a ParamList, so it allocates; keep one for a hot loop).
template <ParameterHolder Net>
double clip_grad_norm(Net& net, double max_norm, ThreadPool* pool = nullptr)
{
    return clip_grad_norm(ParamList<typename Net::value_type>(net), max_norm, pool);
}

}  // namespace parallax::optim
