// parallax/layers/drop_path.hpp: DropPath (stochastic depth), drops whole samples of a residual branch.
//
// Shape-preserving, any rank. timm 0.4.12 semantics (SPEC §1.1): per sample keep = 1 - rate,
// mask = floor(keep + U[0, 1)), y = x / keep * mask; the identity when rate == 0 or in eval mode
// (Huang et al. 2016). Each train forward takes ctx.next_rng() (even at rate 0) and draws sample b's
// U from its split(ctx.first_sample + b), so the noise depends on the seed and the call order, never on the thread count.
//   parallax::DropPath::bind<parallax::Shape<1024, 96>> dp;
//   dp.rate = 0.0142857f;   // run-time: Swin's linspace(0, 0.1, 8) schedule
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/detail/noise_gate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>

namespace parallax {

namespace detail {
// DropPath's passes over `batch` samples of n values, out of line with n at run time (one compiled copy
// for every shape). Forward draws sample b's mask from call.split(first + b): y = x / keep * mask.
template <class T>
PARALLAX_NOINLINE void drop_path_forward(const T* x, T* y, T* mask, std::size_t batch, std::size_t n, T keep, const Rng& call,
                                         std::uint64_t first, ThreadPool* pool)
{
    parallel_for(pool, batch, [&](std::size_t b0, std::size_t b1) {
        for (std::size_t b = b0; b < b1; ++b) {
            Rng r = call.split(first + b);
            const T m = std::floor(keep + T(r.uniform()));
            mask[b] = m;
            for (std::size_t i = 0; i < n; ++i) y[b * n + i] = x[b * n + i] / keep * m;
        }
    });
}
// dx = dy * mask / keep, per sample.
template <class T>
PARALLAX_NOINLINE void drop_path_backward(const T* dy, T* dx, const T* mask, std::size_t batch, std::size_t n, T keep, ThreadPool* pool)
{
    parallel_for(pool, batch, [&](std::size_t b0, std::size_t b1) {
        for (std::size_t b = b0; b < b1; ++b)
            for (std::size_t i = 0; i < n; ++i) dx[b * n + i] = dy[b * n + i] * mask[b] / keep;
    });
}
}  // namespace detail

template <ShapeType InShape, class T = float>
struct DropPathLayer {
    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::uint32_t version = 1;

    float rate = 0.f;  // probability of dropping a sample's branch
    struct Cache {
        Tensor<Shape<1>, T> mask;  // (batch) 0 or 1 per sample; unused when inactive
        T keep = T(1);
        bool active = false;       // false: forward was the identity
    };

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& cache, Context& ctx) const
    {
        // timm divides by keep = 0 at rate 1 (NaN); refuse it instead.
        PARALLAX_ASSERT(rate >= 0.f && rate < 1.f, "parallax::DropPath: rate must lie in [0, 1)");
        const std::optional<Rng> noise = detail::noise_or_copy(x, y, rate, ctx);
        cache.active = noise.has_value();
        if (!noise) return;
        cache.keep = T(1) - T(rate);
        cache.mask.resize(x.batch());
        detail::drop_path_forward(x.data(), y.data(), cache.mask.data(), x.batch(), InShape::size, cache.keep, *noise, ctx.first_sample, ctx.pool);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& cache, Context& ctx)
    {
        dx.resize(x.batch());
        if (!cache.active) {
            std::copy_n(dy.data(), dy.size(), dx.data());
            return;
        }
        PARALLAX_ASSERT(cache.mask.batch() == x.batch(), "parallax::DropPath: backward needs the cache of a forward on the same batch");
        detail::drop_path_backward(dy.data(), dx.data(), cache.mask.data(), x.batch(), InShape::size, cache.keep, ctx.pool);
    }

    template <class F>
    void visit_parameters(F&&)
    {
    }
};

struct DropPath {
    template <ShapeType InShape, class T = float>
    using bind = DropPathLayer<InShape, T>;
};

}  // namespace parallax
