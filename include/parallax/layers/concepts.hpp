// parallax/layers/concepts.hpp: the one layer contract every layer, block and net satisfies.
//
// A bound layer is a struct with static `in_shape`/`out_shape`, a `value_type`, a `Cache` owned by
// the caller (activations kept for backward, so shared weights serve any number of callers), and
//   forward(x, y, cache, ctx) const            writes y (resized to x's batch)
//   backward(x, y, dy, dx, cache, ctx)         writes dx, accumulates every parameter's grad
//   visit_parameters(f)                        f(name, Param&) for every learnable tensor
// Optional capabilities, found with `if constexpr (requires ...)`: `init(Rng&)` (PyTorch's default
// initialisation), `visit_buffers(f)` (non-learned state such as BatchNorm running statistics).
// A config (`Linear<64>`) holds hyper-parameters only and makes the bound layer with `bind<InShape, T>`.
//   static_assert(parallax::Layer<parallax::Linear<64>::bind<parallax::Shape<16, 32>>>);
#pragma once

#include "parallax/autodiff/param.hpp"
#include "parallax/config.hpp"
#include "parallax/core/context.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/shape.hpp"
#include "parallax/core/tensor.hpp"

#include <string>
#include <string_view>

namespace parallax {

template <class L>
concept Layer = requires {
    typename L::in_shape;
    typename L::out_shape;
    typename L::value_type;
    typename L::Cache;
} && ShapeType<typename L::in_shape> && ShapeType<typename L::out_shape>
  && requires(L& l, const L& cl, const Tensor<typename L::in_shape, typename L::value_type>& x,
              Tensor<typename L::out_shape, typename L::value_type>& y,
              const Tensor<typename L::out_shape, typename L::value_type>& dy,
              Tensor<typename L::in_shape, typename L::value_type>& dx, typename L::Cache& cache, Context& ctx) {
         cl.forward(x, y, cache, ctx);
         l.backward(x, y, dy, dx, cache, ctx);
         l.visit_parameters([](std::string_view, auto&) {});
     };

template <class C, class InShape, class T = float>
concept LayerConfig = ShapeType<InShape> && requires { typename C::template bind<InShape, T>; }
                   && Layer<typename C::template bind<InShape, T>>;

// The layer a config makes for an input shape.
template <class C, ShapeType InShape, class T = float>
using bind_t = typename C::template bind<InShape, T>;

// Capabilities, for generic code (nets, the checkpoint writer, initialisation).
template <class L>
void init_layer(L& layer, Rng& rng)
{
    if constexpr (requires { layer.init(rng); }) layer.init(rng);
}

template <class L, class F>
void visit_buffers(L& layer, F&& f)
{
    if constexpr (requires { layer.visit_buffers(f); }) layer.visit_buffers(f);
}

// Wraps a visitor so a child's names come out prefixed: visit a child as `child.visit_parameters(prefixed("conv1", f))`.
template <class F>
auto prefixed(std::string_view prefix, F& f)
{
    return [prefix, &f](std::string_view name, auto& p) { f(std::string_view(join_name(prefix, name)), p); };
}

}  // namespace parallax
