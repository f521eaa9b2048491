// parallax/optim/detail/adam_core.hpp: Adam and AdamW in one (implementation only): options, constructors,
// update and state, so optim/adam.hpp and optim/adamw.hpp are their comments and a name each.
//
// Moment buffers exp_avg and exp_avg_sq are two aligned flat arrays over ParamList's padded index
// space, allocated once; step() walks fixed blocks of it (across the pool when given), so it never
// allocates and its bits do not depend on the thread count. `Decoupled` picks AdamW's p *= 1 - lr wd
// over Adam's g += wd p (Loshchilov & Hutter 2019, Alg. 2).
//   parallax::optim::detail::AdamCore<float, true> core(params, {.lr = 1e-3, .weight_decay = 0.01});
//   core.step();
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/optim/detail/optimizer_base.hpp"
#include "parallax/optim/detail/update_kernels.hpp"
#include "parallax/optim/param_groups.hpp"
#include "parallax/optim/param_list.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

namespace parallax::optim::detail {

// AdamOptions (Decoupled = false) and AdamWOptions (true): the same fields; only the default weight
// decay differs, each PyTorch's own.
template <bool Decoupled>
struct AdamOptionsFor {
    double lr = 1e-3;
    double beta1 = 0.9;
    double beta2 = 0.999;
    double eps = 1e-8;
    double weight_decay = Decoupled ? 1e-2 : 0.0;  // AdamW: decoupled, default 1e-2; Adam: coupled (L2), default 0

    template <class V>
    void fields(V& v)
    {
        v("lr", lr);
        v("beta1", beta1);
        v("beta2", beta2);
        v("eps", eps);
        v("weight_decay", weight_decay);
    }
};

template <class T, bool Decoupled>
class AdamCore : public OptimizerBase<T> {
    using Base = OptimizerBase<T>;

public:
    using options_type = AdamOptionsFor<Decoupled>;

    // Adam and AdamW inherit these two: from a ParamList, or from any net (its visit_parameters).
    explicit AdamCore(ParamList<T> params, const options_type& o = {}, const std::vector<ParamGroup>& groups = {},
                      ThreadPool* pool = nullptr)
        : Base(std::move(params), o.lr, o.weight_decay, groups, pool), beta1_(o.beta1), beta2_(o.beta2), eps_(o.eps),
          exp_avg_(this->params_.padded_size()), exp_avg_sq_(this->params_.padded_size())
    {
        PARALLAX_ASSERT(o.beta1 >= 0 && o.beta1 < 1 && o.beta2 >= 0 && o.beta2 < 1,
                        "parallax::optim::Adam: betas must lie in [0, 1)");
        PARALLAX_ASSERT(o.eps >= 0, "parallax::optim::Adam: eps must be >= 0");
    }
    template <ParameterHolder Net>
    explicit AdamCore(Net& net, const options_type& o = {}, const std::vector<ParamGroup>& groups = {},
                      ThreadPool* pool = nullptr)
        : AdamCore(ParamList<T>(net), o, groups, pool)
    {
    }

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
