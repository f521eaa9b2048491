// parallax/optim/losses.hpp: L1, MSE and Smooth L1 losses with mean reduction (torch.nn.functional semantics).
//
// pred, target, dpred are Tensor<S, T> of any shape; the mean runs over every element of the batch.
// Each returns the loss (summed in double) and, given dpred, writes d loss / d pred into it (resized
// to pred's batch). Smooth L1 is the thesis loss (Eq. 4, beta 1, SPEC Decision 3); on [0, 1] images
// |d| < 1, so it equals 0.5 * MSE there. `LossConfig` picks one at run time (the Table VII ablation).
//   double loss = parallax::optim::smooth_l1_loss(pred, target, dpred, 1.0);
//   net.backward(x, pred, dpred, dx, cache, ctx);
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/tensor.hpp"

#include <cmath>
#include <cstddef>
#include <string>
#include <type_traits>

namespace parallax::optim {

namespace detail {
template <ShapeType S, class T>
void check_loss_args(const Tensor<S, T>& pred, const Tensor<S, T>& target, const char* who)
{
    PARALLAX_ASSERT(pred.batch() == target.batch(), who);
    PARALLAX_ASSERT(pred.size() > 0, who);
}
template <class T>
T sign(T d) noexcept
{
    return T((d > T(0)) - (d < T(0)));  // torch.sign: 0 at 0, so L1's gradient there is 0
}
}  // namespace detail

// mean |pred - target|; d/dpred = sign(pred - target) / N.
template <ShapeType S, class T>
double l1_loss(const Tensor<S, T>& pred, const Tensor<S, T>& target, std::type_identity_t<Tensor<S, T>>* dpred = nullptr)
{
    detail::check_loss_args(pred, target, "parallax::optim::l1_loss: pred and target must hold the same non-empty batch");
    const std::size_t n = pred.size();
    const T inv_n = T(1.0 / double(n));
    double sum = 0;
    for (std::size_t i = 0; i < n; ++i) sum += std::abs(double(pred[i]) - double(target[i]));
    if (dpred) {
        dpred->resize(pred.batch());
        for (std::size_t i = 0; i < n; ++i) (*dpred)[i] = detail::sign(pred[i] - target[i]) * inv_n;
    }
    return sum / double(n);
}

// mean (pred - target)^2; d/dpred = 2 (pred - target) / N.
template <ShapeType S, class T>
double mse_loss(const Tensor<S, T>& pred, const Tensor<S, T>& target, std::type_identity_t<Tensor<S, T>>* dpred = nullptr)
{
    detail::check_loss_args(pred, target, "parallax::optim::mse_loss: pred and target must hold the same non-empty batch");
    const std::size_t n = pred.size();
    const T scale = T(2.0 / double(n));
    double sum = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double d = double(pred[i]) - double(target[i]);
        sum += d * d;
    }
    if (dpred) {
        dpred->resize(pred.batch());
        for (std::size_t i = 0; i < n; ++i) (*dpred)[i] = (pred[i] - target[i]) * scale;
    }
    return sum / double(n);
}

// mean of 0.5 d^2 / beta where |d| < beta, |d| - 0.5 beta elsewhere (d = pred - target); beta = 0 is L1,
// as in torch.nn.SmoothL1Loss. d/dpred = (|d| < beta ? d / beta : sign(d)) / N. (At d = 0 with beta = 0
// torch 1.13 returns -1/N; we return l1_loss's 0.)
template <ShapeType S, class T>
double smooth_l1_loss(const Tensor<S, T>& pred, const Tensor<S, T>& target, std::type_identity_t<Tensor<S, T>>* dpred = nullptr,
                      double beta = 1.0)
{
    PARALLAX_ASSERT(beta >= 0, "parallax::optim::smooth_l1_loss: beta must be >= 0");
    if (beta == 0) return l1_loss(pred, target, dpred);
    detail::check_loss_args(pred, target, "parallax::optim::smooth_l1_loss: pred and target must hold the same non-empty batch");
    const std::size_t n = pred.size();
    double sum = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double d = double(pred[i]) - double(target[i]), a = std::abs(d);
        sum += a < beta ? 0.5 * d * d / beta : a - 0.5 * beta;
    }
    if (dpred) {
        dpred->resize(pred.batch());
        const T inv_n = T(1.0 / double(n)), inv_beta_n = T(1.0 / (beta * double(n))), b = T(beta);
        for (std::size_t i = 0; i < n; ++i) {
            const T d = pred[i] - target[i];
            (*dpred)[i] = std::abs(d) < b ? d * inv_beta_n : detail::sign(d) * inv_n;
        }
    }
    return sum / double(n);
}

// The same three with the gradient as a reference.
template <ShapeType S, class T>
double l1_loss(const Tensor<S, T>& pred, const Tensor<S, T>& target, Tensor<S, T>& dpred)
{
    return l1_loss(pred, target, &dpred);
}
template <ShapeType S, class T>
double mse_loss(const Tensor<S, T>& pred, const Tensor<S, T>& target, Tensor<S, T>& dpred)
{
    return mse_loss(pred, target, &dpred);
}
template <ShapeType S, class T>
double smooth_l1_loss(const Tensor<S, T>& pred, const Tensor<S, T>& target, Tensor<S, T>& dpred, double beta = 1.0)
{
    return smooth_l1_loss(pred, target, &dpred, beta);
}

enum class LossKind { l1, mse, smooth_l1 };

inline LossKind loss_kind_from_name(const std::string& name)
{
    if (name == "l1") return LossKind::l1;
    if (name == "mse" || name == "l2") return LossKind::mse;
    PARALLAX_ASSERT(name == "smooth_l1", "parallax::optim::LossConfig: kind must be \"l1\", \"mse\" (\"l2\") or \"smooth_l1\"");
    return LossKind::smooth_l1;
}

// A loss chosen in a JSON config: {"kind": "smooth_l1", "beta": 1.0}.
struct LossConfig {
    std::string kind = "smooth_l1";  // SPEC Decision 3 (the thesis); "l1" is what the thesis code trains
    double beta = 1.0;               // Smooth L1 only

    template <class V>
    void fields(V& v)
    {
        v("kind", kind);
        v("beta", beta);
    }

    template <ShapeType S, class T>
    double operator()(const Tensor<S, T>& pred, const Tensor<S, T>& target, std::type_identity_t<Tensor<S, T>>* dpred = nullptr) const
    {
        switch (loss_kind_from_name(kind)) {
        case LossKind::l1: return l1_loss(pred, target, dpred);
        case LossKind::mse: return mse_loss(pred, target, dpred);
        case LossKind::smooth_l1: break;
        }
        return smooth_l1_loss(pred, target, dpred, beta);
    }
    template <ShapeType S, class T>
    double operator()(const Tensor<S, T>& pred, const Tensor<S, T>& target, Tensor<S, T>& dpred) const
    {
        return (*this)(pred, target, &dpred);
    }
};

}  // namespace parallax::optim
