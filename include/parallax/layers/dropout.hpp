// parallax/layers/dropout.hpp: Dropout, zeroes each element with probability `rate` in train mode (torch.nn.Dropout).
//
// Shape-preserving, any rank. Kept elements are scaled by 1 / (1 - rate) (inverted dropout, Srivastava
// et al. 2014), so eval mode is the identity. Each train forward takes ctx.next_rng() (even at rate 0,
// so one layer's rate never shifts another's noise) and splits it per sample: the mask depends on the
// seed and the call order only, never on the thread count. Eval forwards draw nothing.
//   parallax::Dropout::bind<parallax::Shape<16, 96>> drop;
//   drop.rate = 0.1f;   // run-time hyper-parameter, PyTorch's default 0.5
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/layers/concepts.hpp"
#include "parallax/layers/detail/noise_gate.hpp"

#include <algorithm>
#include <cstdint>
#include <optional>

namespace parallax {

template <ShapeType InShape, class T = float>
struct DropoutLayer {
    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::uint32_t version = 1;

    float rate = 0.5f;  // probability of zeroing an element
    struct Cache {
        Tensor<InShape, T> mask;  // (batch, InShape) 0 or 1 / (1 - rate); unused when inactive
        bool active = false;      // false: forward was the identity
    };

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& cache, Context& ctx) const
    {
        PARALLAX_ASSERT(rate >= 0.f && rate <= 1.f, "parallax::Dropout: rate must lie in [0, 1]");
        const std::optional<Rng> noise = detail::noise_or_copy(x, y, rate, ctx);
        cache.active = noise.has_value();
        if (!noise) return;
        const Rng call = *noise;
        const std::uint64_t first = ctx.first_sample;
        cache.mask.resize(x.batch());
        const float keep = 1.f - rate;
        const T scale = rate >= 1.f ? T(0) : T(1) / T(keep);
        parallel_for(ctx.pool, x.batch(), [&](std::size_t b0, std::size_t b1) {
            for (std::size_t b = b0; b < b1; ++b) {
                Rng r = call.split(first + b);
                T* m = cache.mask.sample(b);
                for (std::size_t i = 0; i < InShape::size; ++i) m[i] = r.uniform() < keep ? scale : T(0);
                kernels::mul(x.sample(b), static_cast<const T*>(m), y.sample(b), InShape::size);
            }
        });
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& cache, Context& ctx)
    {
        dx.resize(x.batch());
        if (!cache.active) {
            std::copy_n(dy.data(), dy.size(), dx.data());
            return;
        }
        PARALLAX_ASSERT(cache.mask.batch() == x.batch(), "parallax::Dropout: backward needs the cache of a forward on the same batch");
        kernels::for_blocks(ctx.pool, x.size(), kernels::parallel_grain, [&](std::size_t b, std::size_t e) {
            kernels::mul(dy.data() + b, static_cast<const T*>(cache.mask.data() + b), dx.data() + b, e - b);
        });
    }

    template <class F>
    void visit_parameters(F&&)
    {
    }
};

struct Dropout {
    template <ShapeType InShape, class T = float>
    using bind = DropoutLayer<InShape, T>;
};

}  // namespace parallax
