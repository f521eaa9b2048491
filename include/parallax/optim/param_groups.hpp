// parallax/optim/param_groups.hpp: PyTorch-style parameter groups, chosen per Param by a predicate.
//
// A group has a name, optional lr / weight_decay overrides of the optimizer's options, and a
// predicate on (name, shape). A Param joins the first group whose predicate holds; groups without a
// predicate catch the rest (the first such one). `weight_decay_groups` is the Swin / thesis rule of
// SPEC §2: 1-D tensors and names ending in ".bias" go to a no-decay group, group 0 decays.
//   parallax::optim::AdamW opt(net, {.lr = 5e-4, .weight_decay = 0.05}, parallax::optim::weight_decay_groups());
//   // group 0 "decay" (wd 0.05), group 1 "no_decay" (wd 0)
#pragma once

#include "parallax/config.hpp"
#include "parallax/optim/param_list.hpp"

#include <cstddef>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace parallax::optim {

using ParamPredicate = std::function<bool(std::string_view name, std::span<const std::size_t> shape)>;

struct ParamGroup {
    std::string name;
    ParamPredicate select;               // empty: takes every Param no predicated group took
    std::optional<double> lr;            // empty: the optimizer's lr
    std::optional<double> weight_decay;  // empty: the optimizer's weight_decay
};

// Group index of each parameter of `params`. No groups means one group that takes everything.
template <class T>
std::vector<std::size_t> assign_groups(const ParamList<T>& params, const std::vector<ParamGroup>& groups)
{
    std::vector<std::size_t> out(params.size(), 0);
    if (groups.empty()) return out;
    std::size_t fallback = groups.size();
    for (std::size_t g = 0; g < groups.size(); ++g)
        if (!groups[g].select) {
            fallback = g;
            break;
        }
    for (std::size_t i = 0; i < params.size(); ++i) {
        std::size_t chosen = fallback;
        for (std::size_t g = 0; g < groups.size(); ++g)
            if (groups[g].select && groups[g].select(params[i].name, params[i].shape)) {
                chosen = g;
                break;
            }
        PARALLAX_ASSERT(chosen < groups.size(),
                        "parallax::optim::ParamGroup: a parameter matches no group; add a group without a predicate");
        out[i] = chosen;
    }
    return out;
}

// The no-decay rule of Swin's `set_weight_decay` as the thesis code runs it: 1-D tensors (norm
// weights, biases) and names ending in ".bias" are not decayed. Names containing one of
// `no_decay_keywords` are exempt too (official Swin passes {"relative_position_bias_table"}; the
// thesis code decays those tables, SPEC §6 item 10, so the default list is empty).
inline bool is_no_decay(std::string_view name, std::span<const std::size_t> shape,
                        std::span<const std::string> no_decay_keywords = {})
{
    constexpr std::string_view bias = ".bias";
    if (shape.size() == 1) return true;
    if (name == "bias" || (name.size() >= bias.size() && name.substr(name.size() - bias.size()) == bias)) return true;
    for (const auto& k : no_decay_keywords)
        if (!k.empty() && name.find(k) != std::string_view::npos) return true;
    return false;
}

// [ {"decay": optimizer's weight_decay}, {"no_decay": weight_decay 0} ], in PyTorch's param_groups order.
inline std::vector<ParamGroup> weight_decay_groups(std::vector<std::string> no_decay_keywords = {})
{
    std::vector<ParamGroup> g(2);
    g[0].name = "decay";
    g[1].name = "no_decay";
    g[1].weight_decay = 0.0;
    g[1].select = [keys = std::move(no_decay_keywords)](std::string_view name, std::span<const std::size_t> shape) {
        return is_no_decay(name, shape, keys);
    };
    return g;
}

}  // namespace parallax::optim
