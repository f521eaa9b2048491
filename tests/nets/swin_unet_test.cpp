#include "parallax/nets/swin_unet.hpp"

#include "parallax/autodiff/grad_check.hpp"

#include <doctest/doctest.h>

#include <set>
#include <string>
#include <vector>

using namespace parallax;

// The four resolutions of the thesis, as types (instantiating a paper net's layers is cheap; running it is not).
static_assert(std::is_same_v<SwinUNetPaper<Shape<64, 64, 3>>::S3, Shape<4, 4, 768>>);
static_assert(SwinUNetPaper<Shape<64, 64, 3>>::window == 8);
static_assert(SwinUNetPaper<Shape<224, 224, 3>>::window == 7);
static_assert(std::is_same_v<SwinUNetPaper<Shape<224, 224, 3>>::S3, Shape<14, 14, 768>>);
static_assert(SwinUNetPaper<Shape<128, 384, 3>>::window == 8);
static_assert(std::is_same_v<SwinUNetPaper<Shape<128, 384, 3>>::S3, Shape<8, 24, 768>>);
static_assert(SwinUNetPaper<Shape<96, 384, 3>>::window == 6);
static_assert(SwinUNetPaper<Shape<64, 64, 3>>::Latent::feature_size == 12288 + 98304 + 49152 + 24576 + 12288);   // SPEC §1.6: 196,608

TEST_CASE("SwinUNet: the paper preset at 96x384, window 6 has the thesis's 27,640,089 parameters")
{
    auto net = std::make_unique<SwinUNetPaper<Shape<96, 384, 3>>>();
    CHECK(parameter_count(*net) == 27640089);
    std::set<std::string> names;
    net->visit_parameters([&](std::string_view n, auto&) { names.emplace(n); });
    for (const char* want : {"patch_embed.proj.weight", "layers.0.blocks.1.attn.relative_position_bias_table",
                             "layers.2.downsample.reduction.weight", "norm.weight", "image_identity_merge.merge.weight",
                             "layers_up.0.expand.weight", "concat_back_dim.3.weight", "layers_up.1.upsample.norm.bias",
                             "layers_up.3.blocks.0.mlp.fc2.bias", "norm_up.weight", "up.expand.weight", "output.weight",
                             "up_linear.bias"})
        CHECK_MESSAGE(names.count(want) == 1, want);
}

TEST_CASE("SwinUNet: CPU preset runs at 64x64, encode + decode == forward, both directions differ")
{
    using Net = SwinUNetCpu<Shape<64, 64, 3>>;
    auto net = std::make_unique<Net>();
    Rng rng(1);
    net->init(rng);
    Tensor<Shape<64, 64, 3>> x(2), y0, y1, y2;
    fill_uniform(x, rng, 0.f, 1.f);
    auto cache = std::make_unique<Net::Cache>();
    ThreadPool pool(2);
    Context ctx{Mode::eval, &pool};
    net->forward(x, 0.f, y0, *cache, ctx);
    net->forward(x, 1.f, y1, *cache, ctx);
    Net::Latent z;
    net->encode(x, z, *cache, ctx);
    std::size_t features = 0;
    std::vector<std::string> names;
    z.visit([&](std::string_view n, const auto& t) { features += t.size(), names.emplace_back(n); });
    CHECK(features == x.batch() * Net::Latent::feature_size);
    CHECK(names == std::vector<std::string>{"bottleneck", "skip3", "skip2", "skip1", "image"});
    net->decode(z, 0.f, y2, *cache, ctx);
    double diff = 0;
    for (std::size_t i = 0; i < y0.size(); ++i) {
        REQUIRE(y0[i] == y2[i]);
        REQUIRE(y0[i] > 0.f);
        REQUIRE(y0[i] < 1.f);
        diff += std::abs(y0[i] - y1[i]);
    }
    CHECK(diff > 0);
}

// Embed 4, window 2, patch 2 at 16x16: every stage, skip and the head are on the path.
using Tiny = SwinUNet<Shape<16, 16, 3>, 4, 2, 2, Depths<2, 2, 2, 2>, Heads<1, 1, 2, 2>, double>;
static_assert(Tiny::window == 2);
// The net as a unary layer with a fixed direction, for grad_check.
struct Wrapped {
    using in_shape = Shape<16, 16, 3>;
    using out_shape = Shape<16, 16, 3>;
    using value_type = double;
    Tiny net;
    using Cache = Tiny::Cache;
    void forward(const Tensor<in_shape, double>& x, Tensor<out_shape, double>& y, Cache& c, Context& ctx) const { net.forward(x, 1.0, y, c, ctx); }
    void backward(const Tensor<in_shape, double>& x, const Tensor<out_shape, double>& y, const Tensor<out_shape, double>& dy,
                  Tensor<in_shape, double>& dx, Cache& c, Context& ctx)
    {
        net.backward(x, 1.0, y, dy, c, ctx);
        dx = c.dimage;  // the patch embedding's input gradient (the raw-image skip adds to it below)
        for (std::size_t i = 0; i < dx.size(); ++i) dx[i] += c.draw[i];
    }
    template <class F>
    void visit_parameters(F&& f) { net.visit_parameters(f); }
};

TEST_CASE("SwinUNet: gradients of a tiny instance match finite differences")
{
    auto w = std::make_unique<Wrapped>();
    Rng rng(2);
    w->net.init(rng);
    // Larger weights than init, so every path carries signal the differences can see.
    w->net.visit_parameters([&](std::string_view, auto& p) {
        for (auto& v : p.value) v += 0.3 * rng.normal();
    });
    Tensor<Shape<16, 16, 3>, double> x(2);
    fill_uniform(x, rng, 0.0, 1.0);
    Context ctx{Mode::train, nullptr, Rng(5)};   // drop-path on (default rate 0.1), BN-free
    const auto rep = grad_check(*w, x, ctx, 1e-6, 6);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-5);
    CHECK(rep.checked > 100);
}
