// parallax/optim/adamw.hpp: AdamW (Loshchilov & Hutter 2019) with PyTorch's torch.optim.AdamW semantics.
//
// Decoupled weight decay p *= 1 - lr wd before the Adam update, eps outside the square root, no
// amsgrad. The thesis trains view synthesis with AdamW(lr 5e-4, wd 0.05, eps 1e-8) on two groups
// (SPEC §2) and PPO with AdamW(lr 3e-4, eps 1e-5, wd 0.01) (SPEC Decision 18).
//   parallax::optim::AdamW opt(net, {.lr = 5e-4, .weight_decay = 0.05}, parallax::optim::weight_decay_groups());
//   opt.set_lr(schedule(t)); net.backward(...); opt.step(); opt.zero_grad();
#pragma once

#include "parallax/optim/detail/adam_core.hpp"
#include "parallax/optim/param_groups.hpp"
#include "parallax/optim/param_list.hpp"

#include <vector>

namespace parallax::optim {

struct AdamWOptions {
    double lr = 1e-3;
    double beta1 = 0.9;
    double beta2 = 0.999;
    double eps = 1e-8;
    double weight_decay = 1e-2;  // decoupled: torch.optim.AdamW's default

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

template <class T = float>
class AdamW : public detail::AdamCore<T, true> {
public:
    explicit AdamW(ParamList<T> params, const AdamWOptions& o = {}, const std::vector<ParamGroup>& groups = {},
                   ThreadPool* pool = nullptr)
        : detail::AdamCore<T, true>(std::move(params), o.beta1, o.beta2, o.eps, o.lr, o.weight_decay, groups, pool)
    {
    }
    template <ParameterHolder Net>
    explicit AdamW(Net& net, const AdamWOptions& o = {}, const std::vector<ParamGroup>& groups = {},
                   ThreadPool* pool = nullptr)
        : AdamW(ParamList<T>(net), o, groups, pool)
    {
    }
};

template <ParameterHolder Net>
AdamW(Net&, const AdamWOptions& = {}, const std::vector<ParamGroup>& = {}, ThreadPool* = nullptr)
    -> AdamW<typename Net::value_type>;
template <class T>
AdamW(ParamList<T>, const AdamWOptions& = {}, const std::vector<ParamGroup>& = {}, ThreadPool* = nullptr) -> AdamW<T>;

}  // namespace parallax::optim
