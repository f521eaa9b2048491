// parallax/optim/sgd.hpp: stochastic gradient descent with PyTorch's torch.optim.SGD semantics.
//
// d = g + wd p; with momentum mu: buf = d on the first step, mu buf + (1 - dampening) d after;
// d = nesterov ? d + mu buf : buf; p -= lr d (Sutskever et al. 2013 as PyTorch writes it).
// Constructed from any net (its visit_parameters) or a ParamList; parameter groups as param_groups.hpp.
//   parallax::optim::SGD opt(net, {.lr = 0.1, .momentum = 0.9, .weight_decay = 1e-4});
//   net.backward(...); opt.step(); opt.zero_grad();
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/optim/detail/optimizer_base.hpp"
#include "parallax/optim/detail/update_kernels.hpp"
#include "parallax/optim/param_groups.hpp"
#include "parallax/optim/param_list.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace parallax::optim {

struct SGDOptions {
    double lr = 1e-2;  // torch.optim.SGD has no default; pass one
    double momentum = 0.0;
    double dampening = 0.0;
    double weight_decay = 0.0;
    bool nesterov = false;

    template <class V>
    void fields(V& v)
    {
        v("lr", lr);
        v("momentum", momentum);
        v("dampening", dampening);
        v("weight_decay", weight_decay);
        v("nesterov", nesterov);
    }
};

template <class T = float>
class SGD : public detail::OptimizerBase<T> {
    using Base = detail::OptimizerBase<T>;

public:
    explicit SGD(ParamList<T> params, const SGDOptions& o = {}, const std::vector<ParamGroup>& groups = {},
                 ThreadPool* pool = nullptr)
        : Base(std::move(params), o.lr, o.weight_decay, groups, pool), momentum_(o.momentum),
          dampening_(o.dampening), nesterov_(o.nesterov)
    {
        PARALLAX_ASSERT(o.momentum >= 0, "parallax::optim::SGD: momentum must be >= 0");
        PARALLAX_ASSERT(!o.nesterov || (o.momentum > 0 && o.dampening == 0),
                        "parallax::optim::SGD: nesterov needs momentum > 0 and dampening 0 (as in PyTorch)");
        if (momentum_ != 0) momentum_buffer_.resize(this->params_.padded_size());
    }
    template <ParameterHolder Net>
    explicit SGD(Net& net, const SGDOptions& o = {}, const std::vector<ParamGroup>& groups = {},
                 ThreadPool* pool = nullptr)
        : SGD(ParamList<T>(net), o, groups, pool)
    {
    }

    double momentum() const noexcept { return momentum_; }
    double dampening() const noexcept { return dampening_; }
    bool nesterov() const noexcept { return nesterov_; }

    void step()
    {
        T* buf = momentum_buffer_.data();
        this->params_.parallel_blocks(this->pool_, Base::block, [&](std::size_t b, std::size_t e) {
            this->params_.for_range(b, e, [&](std::size_t i, std::size_t lo, std::size_t hi) {
                const auto& p = this->params_[i];
                const auto& g = this->groups_[this->group_of_[i]];
                detail::SgdCoeffs<T> c;
                c.neg_lr = T(-g.lr);
                c.weight_decay = T(g.weight_decay);
                c.momentum = T(momentum_);
                c.one_minus_dampening = T(1.0 - dampening_);
                c.use_momentum = momentum_ != 0;
                c.nesterov = nesterov_;
                c.first_step = this->steps_[i] == 0;
                detail::sgd_update(p.value + lo, p.grad + lo, buf ? buf + p.offset + lo : nullptr, hi - lo, c);
            });
        });
        for (auto& s : this->steps_) ++s;
    }

    // f("<param>.momentum_buffer", span<T>) when momentum is on, then f("<param>.step", span<uint64_t>),
    // for every parameter in order. Writing into the spans restores a checkpoint.
    template <class F>
    void visit_state(F&& f)
    {
        if (momentum_ != 0)
            for (const auto& p : this->params_)
                Base::visit_one(f, p.name, ".momentum_buffer", std::span<T>(momentum_buffer_.data() + p.offset, p.size));
        this->visit_steps(f);
    }

private:
    double momentum_, dampening_;
    bool nesterov_;
    Tensor<Shape<1>, T> momentum_buffer_;  // (padded_size) when momentum != 0, else empty
};

template <ParameterHolder Net>
SGD(Net&, const SGDOptions& = {}, const std::vector<ParamGroup>& = {}, ThreadPool* = nullptr)
    -> SGD<typename Net::value_type>;
template <class T>
SGD(ParamList<T>, const SGDOptions& = {}, const std::vector<ParamGroup>& = {}, ThreadPool* = nullptr) -> SGD<T>;

}  // namespace parallax::optim
