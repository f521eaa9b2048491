// parallax/autodiff/param.hpp: a learnable tensor and its gradient.
//
// A Param holds one sample of shape S (batch 1) for the value and one for the gradient. Layers
// accumulate into `grad` in backward; optimizers, checkpoints and the gradient checker reach every
// Param through the layer's `visit_parameters(f)`, which calls f(name, param).
//   parallax::Param<parallax::Shape<64, 32>> weight;   // (Out, In), zeroed
//   weight.value(0, i, j) = 1.f;
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/tensor.hpp"

#include <string>
#include <string_view>
#include <type_traits>

namespace parallax {

template <ShapeType S, class T = float>
struct Param {
    using shape = S;
    using value_type = T;
    static constexpr std::size_t size = S::size;

    Tensor<S, T> value{1};
    Tensor<S, T> grad{1};

    T* data() noexcept { return value.data(); }
    const T* data() const noexcept { return value.data(); }
    void zero_grad() noexcept { grad.zero(); }
};

template <class P>
struct is_param : std::false_type {};
template <class S, class T>
struct is_param<Param<S, T>> : std::true_type {};

// Anything with visit_parameters: a bound layer, a net, a hand-written bundle of Params.
template <class N>
concept ParameterHolder = requires(N& n) { n.visit_parameters([](std::string_view, auto&) {}); };

// "a" + "b" -> "a.b", the PyTorch state_dict convention; an empty prefix adds nothing. Out of line:
// every visitor of every parameter calls it (inlined, it was copied into each).
PARALLAX_NOINLINE inline std::string join_name(std::string_view prefix, std::string_view name)
{
    std::string s;
    s.reserve(prefix.size() + name.size() + 1);
    s.append(prefix);
    if (!prefix.empty() && !name.empty()) s.push_back('.');
    s.append(name);
    return s;
}

// Zero every gradient of a layer or net.
template <class L>
void zero_grad(L& layer)
{
    layer.visit_parameters([](auto, auto& p) { p.zero_grad(); });
}

// Number of learnable scalars, as PyTorch's sum(p.numel() for p in model.parameters()).
template <class L>
std::size_t parameter_count(L& layer)
{
    std::size_t n = 0;
    layer.visit_parameters([&](auto, auto& p) { n += p.size; });
    return n;
}

}  // namespace parallax
