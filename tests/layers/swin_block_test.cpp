#include "parallax/layers/swin_block.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <sstream>
#include <vector>

using namespace parallax;

using Block = SwinBlockLayer<Shape<8, 8, 4>, 2, 4, 2, 4, double>;

TEST_CASE("SwinBlock: shapes")
{
    static_assert(Layer<Block>);
    static_assert(LayerConfig<SwinBlock<3, 8, 4>, Shape<32, 32, 96>>);
    static_assert(Block::window == 4 && Block::shift == 2);
    static_assert(SwinBlock<24, 8, 4>::bind<Shape<4, 4, 768>>::window == 4);   // clamped at the 64x64 bottleneck
    Block b;
    // norm1 + attn + norm2 + fc1 + fc2, as PyTorch counts them.
    const std::size_t C = 4, attn = 3 * C * C + 3 * C + C * C + C + 49 * 2;
    CHECK(parameter_count(b) == 2 * C + attn + 2 * C + (4 * C * C + 4 * C) + (C * 4 * C + C));
    std::vector<std::string> names;
    b.visit_parameters([&](std::string_view n, auto&) { names.emplace_back(n); });
    CHECK(names.front() == "norm1.weight");
    CHECK(std::find(names.begin(), names.end(), "attn.relative_position_bias_table") != names.end());
    CHECK(names.back() == "mlp.fc2.bias");
}

TEST_CASE("SwinBlock: forward matches the block written out")
{
    Rng rng(1);
    Block b;
    b.init(rng);
    fill_normal(b.norm1.weight.value, rng, 1.0, 0.3);
    fill_normal(b.norm2.bias.value, rng, 0.0, 0.3);
    fill_normal(b.mlp.fc1.weight.value, rng, 0.0, 0.5);
    fill_normal(b.mlp.fc2.weight.value, rng, 0.0, 0.5);
    Tensor<Shape<8, 8, 4>, double> x(2), y;
    fill_normal(x, rng, 0.0, 1.0);
    Block::Cache c;
    Context ctx;
    b.forward(x, y, c, ctx);

    auto layer_norm = [](const double* v, const double* w, const double* bias, double* out, std::size_t n) {
        double m = 0, var = 0;
        for (std::size_t i = 0; i < n; ++i) m += v[i];
        m /= double(n);
        for (std::size_t i = 0; i < n; ++i) var += (v[i] - m) * (v[i] - m);
        var /= double(n);
        for (std::size_t i = 0; i < n; ++i) out[i] = (v[i] - m) / std::sqrt(var + 1e-5) * w[i] + bias[i];
    };
    // Attention itself is checked against loops in window_attention_test; here: LN, residuals, MLP.
    Tensor<Shape<8, 8, 4>, double> n1(2), a;
    for (std::size_t r = 0; r < 2 * 64; ++r)
        layer_norm(x.data() + r * 4, b.norm1.weight.data(), b.norm1.bias.data(), n1.data() + r * 4, 4);
    decltype(b.attn)::Cache ac;
    b.attn.forward(n1, a, ac, ctx);
    for (std::size_t r = 0; r < 2 * 64; ++r) {
        double h[4], n2[4], f1[16];
        for (std::size_t i = 0; i < 4; ++i) h[i] = x[r * 4 + i] + a[r * 4 + i];
        layer_norm(h, b.norm2.weight.data(), b.norm2.bias.data(), n2, 4);
        for (std::size_t o = 0; o < 16; ++o) {
            double acc = b.mlp.fc1.bias.value[o];
            for (std::size_t i = 0; i < 4; ++i) acc += b.mlp.fc1.weight.value[o * 4 + i] * n2[i];
            f1[o] = 0.5 * acc * (1 + std::erf(acc / std::sqrt(2.0)));
        }
        for (std::size_t o = 0; o < 4; ++o) {
            double acc = b.mlp.fc2.bias.value[o];
            for (std::size_t i = 0; i < 16; ++i) acc += b.mlp.fc2.weight.value[o * 16 + i] * f1[i];
            REQUIRE(y[r * 4 + o] == doctest::Approx(h[o] + acc).epsilon(1e-10));
        }
    }
}

TEST_CASE("SwinBlock: gradients match finite differences (eval, and train with drop-path)")
{
    Rng rng(2);
    Block b;
    b.init(rng);
    fill_normal(b.mlp.fc1.weight.value, rng, 0.0, 0.5);
    fill_normal(b.attn.qkv.weight.value, rng, 0.0, 0.5);
    Tensor<Shape<8, 8, 4>, double> x(3);
    fill_normal(x, rng, 0.0, 1.0);
    {
        Context ctx;
        const auto rep = grad_check(b, x, ctx, 1e-6, 32);
        INFO(rep.worst);
        CHECK(rep.max_error < 1e-6);
    }
    {
        b.drop_path.rate = 0.4f;
        Context ctx{Mode::train, nullptr, Rng(9)};
        const auto rep = grad_check(b, x, ctx, 1e-6, 32);
        INFO(rep.worst);
        CHECK(rep.max_error < 1e-6);
    }
}

TEST_CASE("SwinBlock: save/load round trip")
{
    Rng rng(3);
    Block a, b;
    a.init(rng);
    fill_normal(a.norm1.bias.value, rng, 0.0, 0.3);
    std::stringstream s;
    io::save_state(a, s);
    io::load_state(b, s, "memory");
    Tensor<Shape<8, 8, 4>, double> x(1), ya, yb;
    fill_normal(x, rng, 0.0, 1.0);
    Block::Cache c;
    Context ctx;
    a.forward(x, ya, c, ctx);
    b.forward(x, yb, c, ctx);
    for (std::size_t i = 0; i < ya.size(); ++i) CHECK(ya[i] == yb[i]);
}
