// tests/vision/tiny_vs_net.hpp: a tiny stand-in with the view-synthesis nets' API (in_shape == out_shape,
// forward(image, direction, y, cache, ctx), backward(image, direction, y, dy, cache, ctx)), for trainer tests.
//
// conv3x3(3->4) -> BatchNorm2d (running buffers, so checkpoints carry buffers) -> conv1x1(4->3)
// + direction * token (a learned (3) vector, the direction token in miniature) -> sigmoid.
//   parallax::test::TinyVsNet<16, 16> net;  net.init(rng);
#pragma once

#include "parallax/autodiff/param.hpp"
#include "parallax/layers/batch_norm2d.hpp"
#include "parallax/layers/conv2d.hpp"
#include "parallax/layers/sigmoid.hpp"

#include <string>
#include <string_view>

namespace parallax::test {

template <std::size_t H, std::size_t W, class T = float>
struct TinyVsNet {
    using in_shape = Shape<H, W, 3>;
    using out_shape = Shape<H, W, 3>;
    using value_type = T;
    using Hidden = Shape<H, W, 4>;

    using Conv = Conv2dLayer<in_shape, 4, 3, 1, 1, true, T>;
    using Norm = BatchNorm2dLayer<Hidden, T>;
    using Head = Conv2dLayer<Hidden, 3, 1, 1, 0, true, T>;
    using Out = SigmoidLayer<out_shape, T>;
    Conv conv;
    Norm bn;
    Head head;
    Out sigmoid;
    Param<Shape<3>, T> token;  // (3)

    struct Cache {
        typename Conv::Cache conv;
        typename Norm::Cache bn;
        typename Head::Cache head;
        typename Out::Cache sigmoid;
        Tensor<Hidden, T> a, b, da, db;
        Tensor<out_shape, T> z, dz;
        Tensor<in_shape, T> dx;
    };

    void init(Rng& rng)
    {
        conv.init(rng);
        bn.init(rng);
        head.init(rng);
        fill_uniform(token.value, rng, T(-1), T(1));
    }

    void forward(const Tensor<in_shape, T>& x, T direction, Tensor<out_shape, T>& y, Cache& c, Context& ctx) const
    {
        conv.forward(x, c.a, c.conv, ctx);
        bn.forward(c.a, c.b, c.bn, ctx);
        head.forward(c.b, c.z, c.head, ctx);
        for (std::size_t i = 0; i < c.z.size(); ++i) c.z[i] += direction * token.value[i % 3];
        sigmoid.forward(c.z, y, c.sigmoid, ctx);
    }

    void backward(const Tensor<in_shape, T>& x, T direction, const Tensor<out_shape, T>& y, const Tensor<out_shape, T>& dy, Cache& c,
                  Context& ctx)
    {
        sigmoid.backward(c.z, y, dy, c.dz, c.sigmoid, ctx);
        for (std::size_t i = 0; i < c.dz.size(); ++i) token.grad[i % 3] += direction * c.dz[i];
        head.backward(c.b, c.z, c.dz, c.db, c.head, ctx);
        bn.backward(c.a, c.b, c.db, c.da, c.bn, ctx);
        conv.backward(x, c.a, c.da, c.dx, c.conv, ctx);
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        auto prefixed = [&](const char* p) {
            return [&f, p](std::string_view n, auto& t) { f(std::string_view(std::string(p) + std::string(n)), t); };
        };
        conv.visit_parameters(prefixed("conv."));
        bn.visit_parameters(prefixed("bn."));
        head.visit_parameters(prefixed("head."));
        f(std::string_view("token"), token);
    }
    template <class F>
    void visit_buffers(F&& f)
    {
        bn.visit_buffers([&f](std::string_view n, auto& t) { f(std::string_view("bn." + std::string(n)), t); });
    }
};

}  // namespace parallax::test
