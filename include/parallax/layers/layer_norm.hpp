// parallax/layers/layer_norm.hpp: LayerNorm over the last dimension (torch.nn.LayerNorm(C)).
//
// Input and output Shape<..., C> of any rank: every leading index (a token, a pixel) is a row of C
// features, normalised with its own mean and biased variance, then scaled by weight (C) and shifted
// by bias (C); eps = 1e-5, weight 1 and bias 0 at init (Ba et al. 2016, eq. 4; Swin's norm_layer).
// Rows run in blocks across ctx.pool; parameter gradients are summed per chunk, then in chunk order.
//   using Norm = parallax::LayerNorm;
//   Norm::bind<parallax::Shape<1024, 96>> ln;      // 1024 tokens of 96 features
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/layers/concepts.hpp"

#include <algorithm>
#include <cstdint>
#include <vector>

namespace parallax {

namespace detail {
// The passes of every LayerNorm, out of line with their sizes at run time (one compiled copy for
// every shape). Rows (rows, n) of x in blocks of `grain` rows; mean and rstd per row.
template <class T>
PARALLAX_NOINLINE void layer_norm_forward(const T* x, const T* w, const T* b, T* y, T* mean, T* rstd, std::size_t rows, std::size_t n,
                                          std::size_t grain, T eps, ThreadPool* pool)
{
    kernels::for_blocks(pool, rows, grain, [&](std::size_t r0, std::size_t r1) {
        for (std::size_t r = r0; r < r1; ++r) {
            const auto st = kernels::layer_norm_row_forward(x + r * n, w, b, y + r * n, n, eps);
            mean[r] = st.mean;
            rstd[r] = st.rstd;
        }
    });
}
// dx; dw and db += the sums over rows, per chunk of rows into `partial` (chunks, 2, n), then in chunk
// order, so any thread count gives the same bits.
template <class T>
PARALLAX_NOINLINE void layer_norm_backward(const T* x, const T* dy, const T* w, const T* mean, const T* rstd, T* dx, T* dw, T* db,
                                           std::vector<T>& partial, std::size_t rows, std::size_t n, std::size_t grain, ThreadPool* pool)
{
    const std::size_t chunks = kernels::chunk_count(pool, rows, grain);
    partial.assign(chunks * 2 * n, T(0));
    kernels::for_chunks(pool, rows, chunks, [&](std::size_t c, std::size_t r0, std::size_t r1) {
        T* pw = partial.data() + c * 2 * n;
        for (std::size_t r = r0; r < r1; ++r)
            kernels::layer_norm_row_backward(x + r * n, dy + r * n, w, kernels::RowStats<T>{mean[r], rstd[r]}, dx + r * n, pw, pw + n, n);
    });
    for (std::size_t c = 0; c < chunks; ++c) {
        const T* pw = partial.data() + c * 2 * n;
        kernels::add(dw, pw, dw, n);
        kernels::add(db, pw + n, db, n);
    }
}
}  // namespace detail

template <ShapeType InShape, class T = float>
struct LayerNormLayer {
    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::size_t features = InShape::last();
    static constexpr std::size_t rows_per_sample = InShape::size / features;
    static constexpr std::uint32_t version = 1;
    // Rows per block: enough work per block to pay for the fan-out.
    static constexpr std::size_t grain_rows = std::max<std::size_t>(1, kernels::parallel_grain / features);

    T eps = T(1e-5);
    Param<Shape<features>, T> weight;  // (C)
    Param<Shape<features>, T> bias;    // (C)
    struct Cache {
        Tensor<Shape<rows_per_sample>, T> mean;  // (rows) per sample
        Tensor<Shape<rows_per_sample>, T> rstd;  // (rows) 1 / sqrt(var + eps)
        std::vector<T> partial;                  // (chunks, 2, C) dweight and dbias per chunk
    };

    LayerNormLayer() { weight.value.fill(T(1)); }
    void init(Rng&)
    {
        weight.value.fill(T(1));
        bias.value.zero();
    }

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& cache, Context& ctx) const
    {
        y.resize(x.batch());
        cache.mean.resize(x.batch());
        cache.rstd.resize(x.batch());
        detail::layer_norm_forward(x.data(), weight.data(), bias.data(), y.data(), cache.mean.data(), cache.rstd.data(),
                                   x.batch() * rows_per_sample, features, grain_rows, eps, ctx.pool);
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& cache, Context& ctx)
    {
        PARALLAX_ASSERT(cache.mean.batch() == x.batch(),
                        "parallax::LayerNorm: backward needs the cache of a forward on the same batch");
        dx.resize(x.batch());
        detail::layer_norm_backward(x.data(), dy.data(), weight.data(), cache.mean.data(), cache.rstd.data(), dx.data(), weight.grad.data(),
                                    bias.grad.data(), cache.partial, x.batch() * rows_per_sample, features, grain_rows, ctx.pool);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        f(std::string_view("weight"), weight);
        f(std::string_view("bias"), bias);
    }
};

struct LayerNorm {
    template <ShapeType InShape, class T = float>
    using bind = LayerNormLayer<InShape, T>;
};

}  // namespace parallax
