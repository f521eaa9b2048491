// parallax/core/shape.hpp: the compile-time per-sample shape of a tensor.
//
// `Shape<Dims...>` is a flat pack (never a recursive chain), so a diagnostic prints
// `Shape<64, 64, 3>`. Dims are in memory order, row-major: images are (H, W, C), channels last,
// which is also Swin's token layout (L = H*W tokens of C channels). The batch is not part of it.
//   using Image = parallax::Shape<64, 64, 3>;
//   static_assert(Image::size == 12288 && Image::dim(2) == 3);
#pragma once

#include <array>
#include <cstddef>
#include <type_traits>

namespace parallax {

template <std::size_t... Dims>
struct Shape {
    static_assert(((Dims > 0) && ...), "parallax::Shape: every dimension must be positive");
    static constexpr std::size_t rank = sizeof...(Dims);
    static constexpr std::array<std::size_t, rank> dims{Dims...};
    static constexpr std::size_t size = (std::size_t{1} * ... * Dims);

    static constexpr std::size_t dim(std::size_t i) { return dims[i]; }
    // Elements between consecutive indices of dimension i (row-major).
    static constexpr std::size_t stride(std::size_t i)
    {
        std::size_t s = 1;
        for (std::size_t k = i + 1; k < rank; ++k) s *= dims[k];
        return s;
    }
    // Last dimension: the channels of an image, the features of a token.
    static constexpr std::size_t last() { return dims[rank - 1]; }
};

template <class T>
struct is_shape : std::false_type {};
template <std::size_t... Dims>
struct is_shape<Shape<Dims...>> : std::true_type {};
template <class T>
concept ShapeType = is_shape<T>::value;

// Concatenate along the last dimension: Shape<H, W, A> + Shape<H, W, B> -> Shape<H, W, A + B>.
namespace detail {
template <class A, class B, class Idx>
struct concat_last_impl;
template <class A, class B, std::size_t... I>
struct concat_last_impl<A, B, std::index_sequence<I...>> {
    using type = Shape<A::dim(I)..., A::last() + B::last()>;
};
template <class A, std::size_t NewLast, class Idx>
struct with_last_impl;
template <class A, std::size_t NewLast, std::size_t... I>
struct with_last_impl<A, NewLast, std::index_sequence<I...>> {
    using type = Shape<A::dim(I)..., NewLast>;
};
}  // namespace detail

template <ShapeType A, std::size_t NewLast>
using with_last = typename detail::with_last_impl<A, NewLast, std::make_index_sequence<A::rank - 1>>::type;

template <ShapeType A, ShapeType B>
using concat_last = typename detail::concat_last_impl<A, B, std::make_index_sequence<A::rank - 1>>::type;

// Shape checks between components. The template arguments put both shapes into the compiler's
// message ("std::is_same_v<Shape<32, 8, 8>, Shape<64, 8, 8> > evaluates to false"), and `Where`
// names the net or layer that wired them.
template <class Where, class Expected, class Got>
constexpr bool check_same_shape()
{
    static_assert(std::is_same_v<Expected, Got>,
                  "parallax: shape mismatch between adjacent components (Where, Expected, Got are shown above)");
    return std::is_same_v<Expected, Got>;
}

}  // namespace parallax
