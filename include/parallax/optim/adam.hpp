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

struct AdamOptions {
    double lr = 1e-3;
    double beta1 = 0.9;
    double beta2 = 0.999;
    double eps = 1e-8;
    double weight_decay = 0.0;  // coupled (L2): torch.optim.Adam's default is 0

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
class Adam : public detail::AdamCore<T, false> {
public:
    explicit Adam(ParamList<T> params, const AdamOptions& o = {}, const std::vector<ParamGroup>& groups = {},
                  ThreadPool* pool = nullptr)
        : detail::AdamCore<T, false>(std::move(params), o.beta1, o.beta2, o.eps, o.lr, o.weight_decay, groups, pool)
    {
    }
    template <ParameterHolder Net>
    explicit Adam(Net& net, const AdamOptions& o = {}, const std::vector<ParamGroup>& groups = {},
                  ThreadPool* pool = nullptr)
        : Adam(ParamList<T>(net), o, groups, pool)
    {
    }
};

template <ParameterHolder Net>
Adam(Net&, const AdamOptions& = {}, const std::vector<ParamGroup>& = {}, ThreadPool* = nullptr)
    -> Adam<typename Net::value_type>;
template <class T>
Adam(ParamList<T>, const AdamOptions& = {}, const std::vector<ParamGroup>& = {}, ThreadPool* = nullptr) -> Adam<T>;

}  // namespace parallax::optim
