// parallax/nets/sequential.hpp: layers applied one after another, every shape inferred from the input.
//
// `Sequential<InShape, Configs...>` binds each config to the previous output shape, so the input
// shape is the only one written. Parameter names are "0.weight", "1.bias", ... as in torch.nn.Sequential.
// `Seq<Configs...>` is the same chain as a config, for nesting inside other nets.
//   using Net = parallax::Sequential<parallax::Shape<64, 64, 3>, Conv2d<16, 3, 1, 1>, ReLU, MaxPool2d<2>, Flatten, Linear<10>>;
//   static_assert(std::is_same_v<Net::out_shape, parallax::Shape<10>>);
#pragma once

#include "parallax/core/check.hpp"
#include "parallax/core/workspace.hpp"
#include "parallax/layers/concepts.hpp"

#include <algorithm>
#include <string>
#include <tuple>
#include <utility>

namespace parallax {

namespace detail {
template <class InShape, class T, class... Configs>
struct chain {
    using layers = std::tuple<>;
    using out_shape = InShape;
};
template <class InShape, class T, class C, class... Rest>
struct chain<InShape, T, C, Rest...> {
    static_assert(requires { typename C::template bind<InShape, T>; },
                  "parallax::Sequential: every element after the input shape must be a layer config with `bind<InShape, T>`");
    using first = typename C::template bind<InShape, T>;
    static_assert(Layer<first>, "parallax::Sequential: a config bound to this input does not satisfy parallax::Layer");
    using next = chain<typename first::out_shape, T, Rest...>;
    using layers = decltype(std::tuple_cat(std::declval<std::tuple<first>>(), std::declval<typename next::layers>()));
    using out_shape = typename next::out_shape;
};
template <class Tuple>
struct tensors_of;
template <class... Ls>
struct tensors_of<std::tuple<Ls...>> {
    using outputs = std::tuple<Tensor<typename Ls::out_shape, typename Ls::value_type>...>;
    using caches = std::tuple<typename Ls::Cache...>;
    static constexpr std::size_t largest_output = std::max({Ls::out_shape::size...});  // per sample
};
}  // namespace detail

template <ShapeType InShape, class T, class... Configs>
struct SequentialLayer {
    static_assert(sizeof...(Configs) > 0, "parallax::Sequential: needs at least one layer");
    using in_shape = InShape;
    using value_type = T;
    using layers_type = typename detail::chain<InShape, T, Configs...>::layers;
    using out_shape = typename detail::chain<InShape, T, Configs...>::out_shape;
    static constexpr std::size_t depth = sizeof...(Configs);

    layers_type layers;

    struct Cache {
        typename detail::tensors_of<layers_type>::caches layers;
        typename detail::tensors_of<layers_type>::outputs outputs;  // outputs[i] = layer i's output (the last unused: y is the caller's)
    };

    template <std::size_t I>
    auto& get() noexcept { return std::get<I>(layers); }
    template <std::size_t I>
    const auto& get() const noexcept { return std::get<I>(layers); }

    void forward(const Tensor<in_shape, T>& x, Tensor<out_shape, T>& y, Cache& cache, Context& ctx) const
    {
        forward_from<0>(x, y, cache, ctx);
    }

    // d loss / d outputs[i] lives only until layer i's backward has used it, so two buffers of the
    // largest output, alternating, hold them all (on the thread's workspace, for this call).
    void backward(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                  Tensor<in_shape, T>& dx, Cache& cache, Context& ctx)
    {
        Workspace::Frame frame;
        using Grad = Tensor<Shape<detail::tensors_of<layers_type>::largest_output>, T>;
        Grad grads[2];
        if constexpr (depth > 1) grads[0] = frame.take<typename Grad::shape, T>(x.batch()), grads[1] = frame.take<typename Grad::shape, T>(x.batch());
        backward_from<depth - 1>(x, y, dy, dx, cache, grads, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        visit_each([&](auto& layer, std::size_t i) { layer.visit_parameters(prefixed(std::to_string(i), f)); });
    }
    template <class F>
    void visit_buffers(F&& f)
    {
        visit_each([&](auto& layer, std::size_t i) {
            auto g = prefixed(std::to_string(i), f);
            parallax::visit_buffers(layer, g);
        });
    }
    void init(Rng& rng)
    {
        visit_each([&](auto& layer, std::size_t i) {
            Rng r = rng.split(i);
            init_layer(layer, r);
        });
    }

private:
    template <class F>
    void visit_each(F&& f)
    {
        [&]<std::size_t... I>(std::index_sequence<I...>) { (f(std::get<I>(layers), I), ...); }(std::make_index_sequence<depth>{});
    }

    template <std::size_t I, class X>
    void forward_from(const X& x, Tensor<out_shape, T>& y, Cache& cache, Context& ctx) const
    {
        if constexpr (I + 1 == depth) {
            std::get<I>(layers).forward(x, y, std::get<I>(cache.layers), ctx);
            if (ctx.check_finite) check_finite(y, "parallax::Sequential: layer " + std::to_string(I));
        } else {
            auto& out = std::get<I>(cache.outputs);
            std::get<I>(layers).forward(x, out, std::get<I>(cache.layers), ctx);
            if (ctx.check_finite) check_finite(out, "parallax::Sequential: layer " + std::to_string(I));
            forward_from<I + 1>(out, y, cache, ctx);
        }
    }

    // d loss / d outputs[I] of a batch, in grads[I % 2].
    template <std::size_t I, class G>
    static auto grad_view(G* grads, std::size_t batch) noexcept
    {
        using Out = std::tuple_element_t<I, typename detail::tensors_of<layers_type>::outputs>;
        return Out::view(grads[I % 2].data(), batch);
    }

    template <std::size_t I, class G>
    void backward_from(const Tensor<in_shape, T>& x, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy,
                       Tensor<in_shape, T>& dx, Cache& cache, G* grads, Context& ctx)
    {
        auto& layer = std::get<I>(layers);
        const auto& layer_y = [&]() -> const auto& {
            if constexpr (I + 1 == depth) return y; else return std::get<I>(cache.outputs);
        }();
        auto call = [&](const auto& layer_dy) {
            if constexpr (I == 0) {
                layer.backward(x, layer_y, layer_dy, dx, std::get<0>(cache.layers), ctx);
            } else {
                auto layer_dx = grad_view<I - 1>(grads, x.batch());
                layer.backward(std::get<I - 1>(cache.outputs), layer_y, layer_dy, layer_dx, std::get<I>(cache.layers), ctx);
            }
        };
        if constexpr (I + 1 == depth) call(dy);
        else call(grad_view<I>(grads, x.batch()));
        if constexpr (I > 0) backward_from<I - 1>(x, y, dy, dx, cache, grads, ctx);
    }
};

template <ShapeType InShape, class... Configs>
using Sequential = SequentialLayer<InShape, float, Configs...>;

template <class... Configs>
struct Seq {
    template <ShapeType InShape, class T = float>
    using bind = SequentialLayer<InShape, T, Configs...>;
};

}  // namespace parallax
