// parallax/layers/flatten.hpp: one sample of any shape as a vector (torch.nn.Flatten on NHWC data).
//
// Input Shape<Dims...>, output Shape<(Dims * ...)>, values in memory order. Row-major (H, W, C) is
// flattened as h, w, c, which differs from PyTorch's NCHW order (c, h, w): a Linear after Flatten
// loaded from PyTorch needs its input columns permuted. y is a copy: a view would make the caller's
// y alias x and dangle once x reallocates (for a view, use `x.reshape<Shape<N>>()` directly).
//   using Net = parallax::Sequential<parallax::Shape<8, 8, 16>, parallax::Flatten, parallax::Linear<10>>;
//   static_assert(std::is_same_v<parallax::Flatten::bind<parallax::Shape<8, 8, 16>>::out_shape, parallax::Shape<1024>>);
#pragma once

#include "parallax/layers/concepts.hpp"

#include <algorithm>

namespace parallax {

template <ShapeType InShape, class T = float>
struct FlattenLayer {
    using in_shape = InShape;
    using out_shape = Shape<InShape::size>;
    using value_type = T;
    struct Cache {};

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache&, Context&) const
    {
        y.resize(x.batch());
        std::copy_n(x.data(), x.size(), y.data());
    }

    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>&, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache&, Context&)
    {
        PARALLAX_ASSERT(dy.batch() == x.batch(), "parallax::Flatten: dy must hold as many samples as x");
        dx.resize(x.batch());
        std::copy_n(dy.data(), dy.size(), dx.data());
    }

    template <class F>
    void visit_parameters(F&&) {}
};

struct Flatten {
    template <ShapeType InShape, class T = float>
    using bind = FlattenLayer<InShape, T>;
};

}  // namespace parallax
