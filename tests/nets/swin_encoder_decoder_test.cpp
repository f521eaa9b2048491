#include "parallax/nets/swin_encoder_decoder.hpp"

#include "parallax/autodiff/grad_check.hpp"

#include <doctest/doctest.h>

#include <memory>
#include <set>
#include <string>

using namespace parallax;

static_assert(SwinEncoderDecoderPaper<Shape<64, 64, 3>>::Latent::feature_size == 4 * 4 * 768);   // SPEC §1.6: 12,288
static_assert(SwinEncoderDecoderPaper<Shape<224, 224, 3>>::window == 7);
static_assert(SwinEncoderDecoderPaper<Shape<128, 384, 3>>::window == 8);
static_assert(SwinEncoderDecoderPaper<Shape<96, 384, 3>>::window == 6);

TEST_CASE("SwinEncoderDecoder: the U-Net minus concat_back_dim and up_linear")
{
    auto ed = std::make_unique<SwinEncoderDecoderPaper<Shape<96, 384, 3>>>();
    std::set<std::string> names;
    ed->visit_parameters([&](std::string_view n, auto&) { names.emplace(n); });
    CHECK(names.count("concat_back_dim.1.weight") == 0);
    CHECK(names.count("up_linear.weight") == 0);
    CHECK(names.count("output.weight") == 1);
    // 27,640,089 minus three concat Linears (2C -> C with bias) and up_linear (6 -> 3 with bias).
    const std::size_t concat = (768 * 384 + 384) + (384 * 192 + 192) + (192 * 96 + 96);
    CHECK(parameter_count(*ed) == 27640089 - concat - (6 * 3 + 3));
}

// Embed 4, window 2, patch 2 at 16x16, as a unary layer with direction 0.
using Tiny = SwinEncoderDecoder<Shape<16, 16, 3>, 4, 2, 2, Depths<1, 1, 1, 1>, Heads<1, 1, 2, 2>, double>;
struct Wrapped {
    using in_shape = Shape<16, 16, 3>;
    using out_shape = Shape<16, 16, 3>;
    using value_type = double;
    Tiny net;
    using Cache = Tiny::Cache;
    void forward(const Tensor<in_shape, double>& x, Tensor<out_shape, double>& y, Cache& c, Context& ctx) const { net.forward(x, 0.0, y, c, ctx); }
    void backward(const Tensor<in_shape, double>& x, const Tensor<out_shape, double>& y, const Tensor<out_shape, double>& dy,
                  Tensor<in_shape, double>& dx, Cache& c, Context& ctx)
    {
        net.backward(x, 0.0, y, dy, c, ctx);
        dx = c.dimage;
    }
    template <class F>
    void visit_parameters(F&& f) { net.visit_parameters(f); }
};

TEST_CASE("SwinEncoderDecoder: forward runs, encode + decode == forward, gradients match finite differences")
{
    auto w = std::make_unique<Wrapped>();
    Rng rng(3);
    w->net.init(rng);
    w->net.visit_parameters([&](std::string_view, auto& p) {
        for (auto& v : p.value) v += 0.3 * rng.normal();
    });
    Tensor<Shape<16, 16, 3>, double> x(2), y, y2;
    fill_uniform(x, rng, 0.0, 1.0);
    Tiny::Cache c;
    Context eval;
    w->net.forward(x, 0.0, y, c, eval);
    Tiny::Latent z;
    w->net.encode(x, z, c, eval);
    std::size_t features = 0;
    z.visit([&](std::string_view n, const auto& t) { features += t.size(), CHECK(n == "bottleneck"); });
    CHECK(features == x.batch() * Tiny::Latent::feature_size);
    w->net.decode(z, 0.0, y2, c, eval);
    for (std::size_t i = 0; i < y.size(); ++i) REQUIRE(y[i] == y2[i]);
    Context ctx{Mode::train, nullptr, Rng(5)};
    const auto rep = grad_check(*w, x, ctx, 1e-6, 6);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-5);
}
