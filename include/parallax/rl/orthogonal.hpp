// parallax/rl/orthogonal.hpp: orthogonal initialisation (Saxe et al. 2014), as torch.nn.init.orthogonal_.
//
// The (rows, cols) matrix becomes gain * Q, with Q from the QR decomposition of a standard normal
// matrix (transposed first when rows < cols) and signs fixed by diag(R), so Q is uniform over the
// orthogonal matrices. SB3's PPO uses gains sqrt(2) for hidden layers, 0.01 for the policy head and 1
// for the value head.
//   parallax::rl::orthogonal_init(layer.weight.value.data(), out, in, std::sqrt(2.0), rng);
#pragma once

#include "parallax/core/random.hpp"

#include <Eigen/QR>

#include <cstddef>

namespace parallax::rl {

template <class T>
void orthogonal_init(T* w, std::size_t rows, std::size_t cols, double gain, Rng& rng)
{
    const bool flip = rows < cols;
    const auto r = Eigen::Index(flip ? cols : rows), c = Eigen::Index(flip ? rows : cols);
    Eigen::MatrixXd a(r, c);
    for (Eigen::Index i = 0; i < r; ++i)
        for (Eigen::Index j = 0; j < c; ++j) a(i, j) = rng.normal_double();
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
    Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(r, c);
    const Eigen::MatrixXd rr = qr.matrixQR().topLeftCorner(c, c).template triangularView<Eigen::Upper>();
    for (Eigen::Index j = 0; j < c; ++j)
        if (rr(j, j) < 0) q.col(j) = -q.col(j);
    for (std::size_t i = 0; i < rows; ++i)
        for (std::size_t j = 0; j < cols; ++j)
            w[i * cols + j] = static_cast<T>(gain * (flip ? q(Eigen::Index(j), Eigen::Index(i)) : q(Eigen::Index(i), Eigen::Index(j))));
}

}  // namespace parallax::rl
