// parallax/core/eigen_map.hpp: Eigen views of tensors, without copies.
//
// `as_matrix(t)` is the (batch, S::size) row-major matrix over a tensor's storage; `as_matrix(t, rows)`
// reshapes each sample's elements into `rows` rows (a token map (L, C) per sample becomes a
// (batch * L, C) matrix). Writes through the map change the tensor.
//   auto m = parallax::as_matrix(tokens, Tokens::shape::dim(0));   // (batch * L, C)
//   m.rowwise().sum();
#pragma once

#include "parallax/core/tensor.hpp"

#include <Eigen/Core>

namespace parallax {

template <class T>
using MatrixMap = Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
template <class T>
using ConstMatrixMap = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;

template <class S, class T>
MatrixMap<T> as_matrix(Tensor<S, T>& t, std::size_t rows_per_sample = 1)
{
    PARALLAX_ASSERT(rows_per_sample > 0 && S::size % rows_per_sample == 0,
                    "parallax::as_matrix: rows_per_sample must divide the sample size");
    return MatrixMap<T>(t.data(), Eigen::Index(t.batch() * rows_per_sample), Eigen::Index(S::size / rows_per_sample));
}
template <class S, class T>
ConstMatrixMap<T> as_matrix(const Tensor<S, T>& t, std::size_t rows_per_sample = 1)
{
    PARALLAX_ASSERT(rows_per_sample > 0 && S::size % rows_per_sample == 0,
                    "parallax::as_matrix: rows_per_sample must divide the sample size");
    return ConstMatrixMap<T>(t.data(), Eigen::Index(t.batch() * rows_per_sample), Eigen::Index(S::size / rows_per_sample));
}

// A tensor viewing an Eigen matrix's storage (row-major, rows = batch, cols = S::size).
template <class S, class T>
Tensor<S, T> as_tensor(Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>& m)
{
    PARALLAX_ASSERT(std::size_t(m.cols()) == S::size, "parallax::as_tensor: the matrix must have S::size columns");
    return Tensor<S, T>::view(m.data(), std::size_t(m.rows()));
}

}  // namespace parallax
