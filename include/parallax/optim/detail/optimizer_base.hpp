// parallax/optim/detail/optimizer_base.hpp: what SGD, Adam and AdamW share (implementation only).
//
// The flat parameter list, the group of each parameter with the group's lr and weight decay, one
// step counter per parameter (as PyTorch's state[p]["step"]) and the nullable thread pool. The
// derived optimizer owns its moment buffers and its update.
//   struct MyOptimizer : parallax::optim::detail::OptimizerBase<float> { void step(); };
//   // (users take SGD, Adam or AdamW instead)
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/optim/param_groups.hpp"
#include "parallax/optim/param_list.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace parallax::optim::detail {

template <class T>
class OptimizerBase {
public:
    using value_type = T;

    std::size_t group_count() const noexcept { return groups_.size(); }
    const std::string& group_name(std::size_t g) const { return group(g).name; }
    double lr(std::size_t g = 0) const { return group(g).lr; }
    double weight_decay(std::size_t g = 0) const { return group(g).weight_decay; }
    void set_lr(std::size_t g, double lr)
    {
        PARALLAX_ASSERT(lr >= 0, "parallax::optim: the learning rate must be >= 0");
        group(g).lr = lr;
    }
    // Every group at once, as a timm scheduler does.
    void set_lr(double lr)
    {
        for (std::size_t g = 0; g < groups_.size(); ++g) set_lr(g, lr);
    }
    void set_weight_decay(std::size_t g, double wd)
    {
        PARALLAX_ASSERT(wd >= 0, "parallax::optim: weight decay must be >= 0");
        group(g).weight_decay = wd;
    }

    const ParamList<T>& params() const noexcept { return params_; }
    std::size_t group_of(std::size_t param) const { return group_of_.at(param); }
    // Steps taken by parameter i (PyTorch's state[p]["step"]).
    std::uint64_t steps(std::size_t param = 0) const { return steps_.at(param); }

    void zero_grad() const noexcept { params_.zero_grad(); }
    ThreadPool* pool() const noexcept { return pool_; }
    void set_pool(ThreadPool* pool) noexcept { pool_ = pool; }

protected:
    struct Group {
        std::string name;
        double lr = 0;
        double weight_decay = 0;
    };
    // Elements per unit of parallel work: big enough that the fan-out pays, a multiple of ParamList::align.
    static constexpr std::size_t block = std::size_t{1} << 15;

    OptimizerBase(ParamList<T> params, double lr, double weight_decay, const std::vector<ParamGroup>& groups,
                  ThreadPool* pool)
        : params_(std::move(params)), group_of_(assign_groups(params_, groups)), steps_(params_.size(), 0), pool_(pool)
    {
        PARALLAX_ASSERT(lr >= 0, "parallax::optim: the learning rate must be >= 0");
        PARALLAX_ASSERT(weight_decay >= 0, "parallax::optim: weight decay must be >= 0");
        if (groups.empty()) groups_.push_back({"all", lr, weight_decay});
        for (const auto& g : groups) {
            groups_.push_back({g.name, g.lr.value_or(lr), g.weight_decay.value_or(weight_decay)});
            PARALLAX_ASSERT(groups_.back().lr >= 0 && groups_.back().weight_decay >= 0,
                            "parallax::optim::ParamGroup: lr and weight decay must be >= 0");
        }
    }

    Group& group(std::size_t g)
    {
        PARALLAX_ASSERT(g < groups_.size(), "parallax::optim: group index out of range");
        return groups_[g];
    }
    const Group& group(std::size_t g) const
    {
        PARALLAX_ASSERT(g < groups_.size(), "parallax::optim: group index out of range");
        return groups_[g];
    }

    // f(name + suffix, span) for one parameter; the name is built here and lives for the call only.
    template <class F, class U>
    static void visit_one(F& f, const std::string& param_name, const char* suffix, std::span<U> values)
    {
        std::string name = param_name;
        name += suffix;
        f(std::string_view(name), values);
    }
    template <class F>
    void visit_steps(F& f)
    {
        for (std::size_t i = 0; i < params_.size(); ++i)
            visit_one(f, params_[i].name, ".step", std::span<std::uint64_t>(&steps_[i], 1));
    }

    ParamList<T> params_;
    std::vector<std::size_t> group_of_;  // (params)
    std::vector<Group> groups_;
    std::vector<std::uint64_t> steps_;   // (params)
    ThreadPool* pool_ = nullptr;
};

}  // namespace parallax::optim::detail
