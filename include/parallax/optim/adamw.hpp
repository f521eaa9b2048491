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

using AdamWOptions = detail::AdamOptionsFor<true>;

template <class T = float>
class AdamW : public detail::AdamCore<T, true> {
public:
    using detail::AdamCore<T, true>::AdamCore;
};

template <ParameterHolder Net>
AdamW(Net&, const AdamWOptions& = {}, const std::vector<ParamGroup>& = {}, ThreadPool* = nullptr)
    -> AdamW<typename Net::value_type>;
template <class T>
AdamW(ParamList<T>, const AdamWOptions& = {}, const std::vector<ParamGroup>& = {}, ThreadPool* = nullptr) -> AdamW<T>;

}  // namespace parallax::optim
