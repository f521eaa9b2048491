// parallax/layers/batch_norm2d.hpp: BatchNorm2d over the channels of Shape<H, W, C> (torch.nn.BatchNorm2d(C)).
//
// Train mode normalises with the batch's statistics over (N, H, W) (biased variance) and updates the
// running statistics with momentum 0.1 and the *unbiased* variance; eval mode uses the running ones.
// eps 1e-5, weight 1, bias 0, running_mean 0, running_var 1 at init (Ioffe & Szegedy 2015, Alg. 1;
// PyTorch semantics, the CNN conv_block's norm, SPEC §1.3). Train forward writes the running buffers.
//   parallax::BatchNorm2d::bind<parallax::Shape<64, 64, 16>> bn;   // (64, 64, 16) -> (64, 64, 16)
//   bn.forward(x, y, cache, ctx);   // ctx.mode: Mode::train (batch stats) or Mode::eval (running stats)
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/layers/concepts.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace parallax {

template <ShapeType InShape, class T = float>
struct BatchNorm2dLayer {
    static_assert(InShape::rank == 3,
                  "parallax::BatchNorm2d: the input must be an image Shape<H, W, C> (channels last); "
                  "use LayerNorm for tokens or feature vectors");
    using in_shape = InShape;
    using out_shape = InShape;
    using value_type = T;
    static constexpr std::size_t channels = InShape::last();
    static constexpr std::size_t pixels = InShape::dim(0) * InShape::dim(1);
    static constexpr std::uint32_t version = 1;
    static constexpr std::size_t grain_rows = std::max<std::size_t>(1, kernels::parallel_grain / channels);

    T eps = T(1e-5);
    T momentum = T(0.1);  // running = (1 - momentum) running + momentum batch, as PyTorch
    Param<Shape<channels>, T> weight;  // (C)
    Param<Shape<channels>, T> bias;    // (C)
    // Buffers, not learned. Mutable: eval forward is const and reads them, train forward updates them,
    // so one layer must not run train forwards from several threads at once.
    mutable Tensor<Shape<channels>, T> running_mean{1};  // (C)
    mutable Tensor<Shape<channels>, T> running_var{1};   // (C) unbiased
    struct Cache {
        Tensor<Shape<channels>, T> mean{1};   // (C) the statistics the forward normalised with
        Tensor<Shape<channels>, T> rstd{1};   // (C) 1 / sqrt(var + eps)
        bool batch_stats = false;             // train-mode forward: dx flows through the statistics
        std::size_t batch = 0;
        std::vector<double> partial;          // (chunks, 2, C) per-chunk sums
        std::vector<T> coef;                  // (3, C) the per-channel affine maps of a pass
    };

    BatchNorm2dLayer() { reset(); }
    void init(Rng&) { reset(); }  // torch's reset_parameters, which also resets the running statistics

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& cache, Context& ctx) const
    {
        const std::size_t rows = x.batch() * pixels;
        y.resize(x.batch());
        cache.batch = x.batch();
        cache.batch_stats = ctx.training();
        if (cache.batch_stats) {
            PARALLAX_ASSERT(rows > 1, "parallax::BatchNorm2d: train mode needs more than one value per channel");
            // Two passes (mean, then squared deviations), each summed in double per chunk: no cancellation.
            channel_sums(x.data(), nullptr, nullptr, rows, cache, ctx.pool);
            for (std::size_t c = 0; c < channels; ++c) cache.mean[c] = T(sum_of(cache, c, 0) / double(rows));
            channel_sums(x.data(), nullptr, cache.mean.data(), rows, cache, ctx.pool);
            for (std::size_t c = 0; c < channels; ++c) {
                const double var = sum_of(cache, c, 1) / double(rows);
                cache.rstd[c] = T(1.0 / std::sqrt(var + double(eps)));
                running_mean[c] = (T(1) - momentum) * running_mean[c] + momentum * cache.mean[c];
                running_var[c] = (T(1) - momentum) * running_var[c] + momentum * T(var * double(rows) / double(rows - 1));
            }
        } else {
            for (std::size_t c = 0; c < channels; ++c) {
                cache.mean[c] = running_mean[c];
                cache.rstd[c] = T(1) / std::sqrt(running_var[c] + eps);
            }
        }
        // y = x * scale + shift per channel, scale = w rstd, shift = b - mean scale.
        cache.coef.resize(3 * channels);
        T* scale = cache.coef.data();
        T* shift = scale + channels;
        for (std::size_t c = 0; c < channels; ++c) {
            scale[c] = weight.value[c] * cache.rstd[c];
            shift[c] = bias.value[c] - cache.mean[c] * scale[c];
        }
        kernels::for_blocks(ctx.pool, rows, grain_rows, [&](std::size_t r0, std::size_t r1) {
            for (std::size_t r = r0; r < r1; ++r)
                kernels::mul_add(x.data() + r * channels, scale, shift, y.data() + r * channels, channels);
        });
    }

    // With xhat = (x - mean) rstd: dbias += sum dy, dweight += sum dy xhat, and
    //   train: dx = w rstd (dy - mean(dy) - xhat mean(dy xhat))     (the statistics depend on x)
    //   eval:  dx = w rstd dy
    // Both are dx = A dy + B x + C per channel, applied as two mul_add passes.
    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& cache, Context& ctx)
    {
        PARALLAX_ASSERT(cache.batch == x.batch(), "parallax::BatchNorm2d: backward needs the cache of a forward on the same batch");
        const std::size_t rows = x.batch() * pixels;
        dx.resize(x.batch());
        channel_sums(dy.data(), x.data(), cache.mean.data(), rows, cache, ctx.pool);
        cache.coef.resize(3 * channels);
        T* a = cache.coef.data();
        T* b = a + channels;
        T* k = b + channels;
        for (std::size_t c = 0; c < channels; ++c) {
            const double sdy = sum_of(cache, c, 0);
            const double sdy_xhat = sum_of(cache, c, 1) * double(cache.rstd[c]);
            bias.grad[c] += T(sdy);
            weight.grad[c] += T(sdy_xhat);
            const double k1 = double(weight.value[c]) * double(cache.rstd[c]);
            a[c] = T(k1);
            if (cache.batch_stats) {
                const double bb = -k1 * double(cache.rstd[c]) * sdy_xhat / double(rows);
                b[c] = T(bb);
                k[c] = T(-k1 * sdy / double(rows) - bb * double(cache.mean[c]));
            } else {
                b[c] = T(0);
                k[c] = T(0);
            }
        }
        kernels::for_blocks(ctx.pool, rows, grain_rows, [&](std::size_t r0, std::size_t r1) {
            for (std::size_t r = r0; r < r1; ++r) {
                T* out = dx.data() + r * channels;
                kernels::mul_add(x.data() + r * channels, b, k, out, channels);
                kernels::mul_add(dy.data() + r * channels, a, static_cast<const T*>(out), out, channels);
            }
        });
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        f(std::string_view("weight"), weight);
        f(std::string_view("bias"), bias);
    }
    // PyTorch's state_dict also holds num_batches_tracked, which only matters for momentum=None.
    template <class F>
    void visit_buffers(F&& f)
    {
        f(std::string_view("running_mean"), running_mean);
        f(std::string_view("running_var"), running_var);
    }

private:
    void reset()
    {
        weight.value.fill(T(1));
        bias.value.zero();
        running_mean.zero();
        running_var.fill(T(1));
    }

    // Per channel over all rows, into cache.partial (chunk, 2, C) as doubles:
    //   [0] = sum v, [1] = sum v * (u - mean) when u is given, else sum (v - mean)^2 when mean is given.
    void channel_sums(const T* v, const T* u, const T* mean, std::size_t rows, Cache& cache, ThreadPool* pool) const
    {
        const std::size_t chunks = kernels::chunk_count(pool, rows, grain_rows);
        cache.partial.assign(chunks * 2 * channels, 0.0);
        kernels::for_chunks(pool, rows, chunks, [&](std::size_t ch, std::size_t r0, std::size_t r1) {
            double* s0 = cache.partial.data() + ch * 2 * channels;
            double* s1 = s0 + channels;
            for (std::size_t r = r0; r < r1; ++r) {
                const T* vr = v + r * channels;
                if (u) {
                    const T* ur = u + r * channels;
                    for (std::size_t c = 0; c < channels; ++c) {
                        s0[c] += double(vr[c]);
                        s1[c] += double(vr[c]) * (double(ur[c]) - double(mean[c]));
                    }
                } else if (mean) {
                    for (std::size_t c = 0; c < channels; ++c) {
                        const double d = double(vr[c]) - double(mean[c]);
                        s1[c] += d * d;
                    }
                } else {
                    for (std::size_t c = 0; c < channels; ++c) s0[c] += double(vr[c]);
                }
            }
        });
    }
    // Sum k (0 or 1) of channel c over the chunks, in chunk order.
    double sum_of(const Cache& cache, std::size_t c, std::size_t k) const
    {
        const std::size_t chunks = cache.partial.size() / (2 * channels);
        double s = 0;
        for (std::size_t ch = 0; ch < chunks; ++ch) s += cache.partial[(ch * 2 + k) * channels + c];
        return s;
    }
};

struct BatchNorm2d {
    template <ShapeType InShape, class T = float>
    using bind = BatchNorm2dLayer<InShape, T>;
};

}  // namespace parallax
