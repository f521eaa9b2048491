// parallax/optim/detail/adam_core.hpp: the Adam update shared by Adam and AdamW (implementation only).
//
// Moment buffers exp_avg and exp_avg_sq are two aligned flat arrays over ParamList's padded index
// space, allocated once; step() walks fixed blocks of it (across the pool when given), so it never
// allocates and its bits do not depend on the thread count. `Decoupled` picks AdamW's p *= 1 - lr wd
// over Adam's g += wd p (Loshchilov & Hutter 2019, Alg. 2).
//   parallax::optim::detail::AdamCore<float, true> core(params, 0.9, 0.999, 1e-8, 1e-3, 0.01, {}, nullptr);
//   core.step();
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/optim/detail/optimizer_base.hpp"
#include "parallax/optim/detail/update_kernels.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace parallax::optim::detail {

template <class T, bool Decoupled>
class AdamCore : public OptimizerBase<T> {
    using Base = OptimizerBase<T>;

public:
    double beta1() const noexcept { return beta1_; }
    double beta2() const noexcept { return beta2_; }
    double eps() const noexcept { return eps_; }

    void step()
    {
        for (auto& s : this->steps_) ++s;
        T* m = exp_avg_.data();
        T* v = exp_avg_sq_.data();
        this->params_.parallel_blocks(this->pool_, Base::block, [&](std::size_t b, std::size_t e) {
            this->params_.for_range(b, e, [&](std::size_t i, std::size_t lo, std::size_t hi) {
                const auto& p = this->params_[i];
                const AdamCoeffs<T> c = coeffs(i);
                adam_update(p.value + lo, p.grad + lo, m + p.offset + lo, v + p.offset + lo, hi - lo, c);
            });
        });
    }

    // f("<param>.exp_avg", span<T>), f("<param>.exp_avg_sq", span<T>), f("<param>.step", span<uint64_t>)
    // for every parameter, in order. Writing into the spans restores a checkpoint.
    template <class F>
    void visit_state(F&& f)
    {
        for (std::size_t i = 0; i < this->params_.size(); ++i) {
            const auto& p = this->params_[i];
            Base::visit_one(f, p.name, ".exp_avg", std::span<T>(exp_avg_.data() + p.offset, p.size));
            Base::visit_one(f, p.name, ".exp_avg_sq", std::span<T>(exp_avg_sq_.data() + p.offset, p.size));
        }
        this->visit_steps(f);
    }

protected:
    AdamCore(ParamList<T> params, double beta1, double beta2, double eps, double lr, double weight_decay,
             const std::vector<ParamGroup>& groups, ThreadPool* pool)
        : Base(std::move(params), lr, weight_decay, groups, pool), beta1_(beta1), beta2_(beta2), eps_(eps),
          exp_avg_(this->params_.padded_size()), exp_avg_sq_(this->params_.padded_size())
    {
        PARALLAX_ASSERT(beta1 >= 0 && beta1 < 1 && beta2 >= 0 && beta2 < 1,
                        "parallax::optim::Adam: betas must lie in [0, 1)");
        PARALLAX_ASSERT(eps >= 0, "parallax::optim::Adam: eps must be >= 0");
    }

private:
    AdamCoeffs<T> coeffs(std::size_t i) const
    {
        const auto& g = this->groups_[this->group_of_[i]];
        const double t = double(this->steps_[i]);
        AdamCoeffs<T> c;
        if constexpr (Decoupled) c.decay = T(1.0 - g.lr * g.weight_decay);
        else c.weight_decay = T(g.weight_decay);
        c.beta1 = T(beta1_);
        c.one_minus_beta1 = T(1.0 - beta1_);
        c.beta2 = T(beta2_);
        c.one_minus_beta2 = T(1.0 - beta2_);
        c.bias_correction2_sqrt = T(std::sqrt(1.0 - std::pow(beta2_, t)));
        c.eps = T(eps_);
        c.neg_step_size = T(-(g.lr / (1.0 - std::pow(beta1_, t))));
        return c;
    }

    double beta1_, beta2_, eps_;
    Tensor<Shape<1>, T> exp_avg_;     // (padded_size): first moment
    Tensor<Shape<1>, T> exp_avg_sq_;  // (padded_size): second moment
};

}  // namespace parallax::optim::detail
