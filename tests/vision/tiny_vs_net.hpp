// tests/vision/tiny_vs_net.hpp: a tiny stand-in with the view-synthesis nets' API (in_shape == out_shape,
// forward(image, direction, y, cache, ctx), backward(image, direction, y, dy, cache, ctx)), for trainer tests.
//
// conv3x3(3->4) -> BatchNorm2d (running buffers, so checkpoints carry buffers) -> conv1x1(4->3)
// + direction * token (a learned (3) vector, the direction token in miniature) -> sigmoid. With
// WithNorm = false the BatchNorm is skipped (its parameters stay, untouched): a net whose samples do not
// meet in the forward pass, for data-parallel tests. MemoryPairs: in-memory pairs with a loader's API;
// small_vs_options: the trainer tests' schedule.
//   parallax::test::TinyVsNet<16, 16> net;  net.init(rng);
//   const parallax::test::MemoryPairs<16> data(10);
#pragma once

#include "parallax/autodiff/param.hpp"
#include "parallax/layers/batch_norm2d.hpp"
#include "parallax/layers/conv2d.hpp"
#include "parallax/layers/sigmoid.hpp"
#include "parallax/vision/view_synthesis_trainer.hpp"

#include <algorithm>
#include <span>
#include <string>
#include <string_view>

namespace parallax::test {

template <std::size_t H, std::size_t W, class T = float, bool WithNorm = true>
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
        if constexpr (WithNorm) bn.forward(c.a, c.b, c.bn, ctx);
        else c.b = c.a;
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
        if constexpr (WithNorm) bn.backward(c.a, c.b, c.db, c.da, c.bn, ctx);
        else c.da = c.db;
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

// A short schedule with a large learning rate, so a few steps of a trainer test move the weights.
inline vision::ViewSynthesisTrainOptions small_vs_options(std::size_t batch)
{
    vision::ViewSynthesisTrainOptions o;
    o.batch = batch;
    o.epochs = 3;
    o.warmup_epochs = 1;
    o.adamw.lr = 1e-2;
    o.warmup_lr = 1e-3;
    o.min_lr = 1e-4;
    return o;
}

// In-memory pairs: the right image is the left one shifted one pixel, plus a tint, so there is something to learn.
template <std::size_t Side>
struct MemoryPairs {
    using Img = Shape<Side, Side, 3>;
    Tensor<Img> left, right;
    explicit MemoryPairs(std::size_t n, std::uint64_t seed = 9) : left(n), right(n)
    {
        Rng rng(seed);
        fill_uniform(left, rng, 0.f, 1.f);
        for (std::size_t k = 0; k < n; ++k)
            for (std::size_t y = 0; y < Side; ++y)
                for (std::size_t x = 0; x < Side; ++x)
                    for (std::size_t c = 0; c < 3; ++c) right(k, y, x, c) = 0.8f * left(k, y, (x + 1) % Side, c) + 0.1f;
    }
    std::size_t size() const { return left.batch(); }
    void load_batch(std::span<const std::size_t> ks, Tensor<Img>& l, Tensor<Img>& r, ThreadPool*) const
    {
        l.resize(ks.size());
        r.resize(ks.size());
        for (std::size_t b = 0; b < ks.size(); ++b) {
            std::copy_n(left.sample(ks[b]), Img::size, l.sample(b));
            std::copy_n(right.sample(ks[b]), Img::size, r.sample(b));
        }
    }
};

}  // namespace parallax::test
