// parallax/layers/detail/relu_in_place.hpp: ReLU on a tensor in place, and its backward read from the output.
//
// y > 0 exactly where x > 0, so a block that ends in ReLU can keep one tensor per BN-ReLU pair
// instead of two (ConvBlock, UpConv). Implementation detail of those blocks.
#pragma once

#include "parallax/core/kernels.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/core/thread_pool.hpp"

namespace parallax::detail {

template <class S, class T>
void relu_in_place(Tensor<S, T>& t, ThreadPool* pool)
{
    kernels::for_blocks(pool, t.size(), kernels::parallel_grain,
                        [&](std::size_t b, std::size_t e) { kernels::relu_forward(t.data() + b, t.data() + b, e - b); });
}

// dx may be dy (elementwise).
template <class S, class T>
void relu_backward_from_output(const Tensor<S, T>& y, const Tensor<S, T>& dy, Tensor<S, T>& dx, ThreadPool* pool)
{
    dx.resize(y.batch());
    kernels::for_blocks(pool, y.size(), kernels::parallel_grain, [&](std::size_t b, std::size_t e) {
        kernels::relu_backward(y.data() + b, dy.data() + b, dx.data() + b, e - b);
    });
}

}  // namespace parallax::detail
