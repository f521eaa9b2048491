// parallax/layers/concat.hpp: channel concatenation of two images or token maps, a binary op.
//
// Shape<..., A> and Shape<..., B> with equal leading dims -> Shape<..., A + B>, order [a, b] along the
// last dimension: torch.cat((a, b), dim=1) in NCHW, the U-Net skip `cat((e4, d5))` with the encoder
// first (SPEC §1.4). Backward splits dy into da and db.
//   parallax::ConcatLayer<parallax::Shape<8, 8, 448>, parallax::Shape<8, 8, 448>> cat;
//   cat.forward(skip, up, y);                                    // y: Shape<8, 8, 896>
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/context.hpp"
#include "parallax/core/shape.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/core/thread_pool.hpp"

#include <algorithm>
#include <cstddef>
#include <type_traits>

namespace parallax {

namespace detail {
// Both shapes sit in the template arguments, so the compiler prints them when the check fails.
template <class ShapeA, class ShapeB>
constexpr bool concat_leading_dims_match()
{
    static_assert(ShapeA::rank == ShapeB::rank, "parallax::Concat: both inputs must have the same rank (ShapeA, ShapeB shown above)");
    static_assert(std::is_same_v<with_last<ShapeA, 1>, with_last<ShapeB, 1>>,
                  "parallax::Concat: the inputs must agree on every dimension but the last (ShapeA, ShapeB shown "
                  "above); resize or pool one of them first");
    return true;
}

// Rows of y = [a (ca values), b (cb values)], and back: out of line with the widths at run time (one
// compiled copy for every pair of shapes).
template <class T>
PARALLAX_NOINLINE void concat_rows(const T* a, std::size_t ca, const T* b, std::size_t cb, T* y, std::size_t rows, ThreadPool* pool)
{
    parallel_for(pool, rows, [&](std::size_t r0, std::size_t r1) {
        for (std::size_t r = r0; r < r1; ++r) {
            std::copy_n(a + r * ca, ca, y + r * (ca + cb));
            std::copy_n(b + r * cb, cb, y + r * (ca + cb) + ca);
        }
    });
}
template <class T>
PARALLAX_NOINLINE void split_rows(const T* y, std::size_t ca, std::size_t cb, T* a, T* b, std::size_t rows, ThreadPool* pool)
{
    parallel_for(pool, rows, [&](std::size_t r0, std::size_t r1) {
        for (std::size_t r = r0; r < r1; ++r) {
            std::copy_n(y + r * (ca + cb), ca, a + r * ca);
            std::copy_n(y + r * (ca + cb) + ca, cb, b + r * cb);
        }
    });
}
}  // namespace detail

template <ShapeType ShapeA, ShapeType ShapeB, class T = float>
struct ConcatLayer {
    static_assert(detail::concat_leading_dims_match<ShapeA, ShapeB>());
    using a_shape = ShapeA;
    using b_shape = ShapeB;
    using out_shape = concat_last<ShapeA, ShapeB>;
    using value_type = T;
    static constexpr std::size_t a_channels = ShapeA::last(), b_channels = ShapeB::last();
    static constexpr std::size_t channels = a_channels + b_channels;
    static constexpr std::size_t rows = ShapeA::size / a_channels;  // pixels or tokens per sample

    void forward(const Tensor<ShapeA, T>& a, const Tensor<ShapeB, T>& b, Tensor<out_shape, T>& y, ThreadPool* pool = nullptr) const
    {
        PARALLAX_ASSERT(a.batch() == b.batch(), "parallax::Concat: both inputs must hold the same batch");
        y.resize(a.batch());
        detail::concat_rows(a.data(), a_channels, b.data(), b_channels, y.data(), a.batch() * rows, pool);
    }
    void forward(const Tensor<ShapeA, T>& a, const Tensor<ShapeB, T>& b, Tensor<out_shape, T>& y, Context& ctx) const
    {
        forward(a, b, y, ctx.pool);
    }

    // Writes da and db (they are the inputs' gradients, not accumulated).
    void backward(const Tensor<out_shape, T>& dy, Tensor<ShapeA, T>& da, Tensor<ShapeB, T>& db, ThreadPool* pool = nullptr) const
    {
        da.resize(dy.batch());
        db.resize(dy.batch());
        detail::split_rows(dy.data(), a_channels, b_channels, da.data(), db.data(), dy.batch() * rows, pool);
    }
    void backward(const Tensor<out_shape, T>& dy, Tensor<ShapeA, T>& da, Tensor<ShapeB, T>& db, Context& ctx) const
    {
        backward(dy, da, db, ctx.pool);
    }
};

}  // namespace parallax
