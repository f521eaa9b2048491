// parallax/optim/adam.hpp: Adam (Kingma & Ba 2015) with PyTorch's torch.optim.Adam semantics.
//
// L2 weight decay is added to the gradient (g += wd p); eps is added outside the square root of the
// bias-corrected second moment: p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps). No amsgrad.
// Constructed from any net (its visit_parameters) or a ParamList; parameter groups as param_groups.hpp.
//   parallax::optim::Adam opt(net, {.lr = 3e-4, .eps = 1e-5});
//   net.backward(...); opt.step(); opt.zero_grad();
#pragma once

#include "parallax/optim/detail/adam_core.hpp"
#include "parallax/optim/param_groups.hpp"
#include "parallax/optim/param_list.hpp"

#include <vector>

namespace parallax::optim {

using AdamOptions = detail::AdamOptionsFor<false>;

template <class T = float>
class Adam : public detail::AdamCore<T, false> {
public:
    using detail::AdamCore<T, false>::AdamCore;
};

template <ParameterHolder Net>
Adam(Net&, const AdamOptions& = {}, const std::vector<ParamGroup>& = {}, ThreadPool* = nullptr)
    -> Adam<typename Net::value_type>;
template <class T>
Adam(ParamList<T>, const AdamOptions& = {}, const std::vector<ParamGroup>& = {}, ThreadPool* = nullptr) -> Adam<T>;

}  // namespace parallax::optim
