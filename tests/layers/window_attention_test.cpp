#include "parallax/layers/window_attention.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <sstream>
#include <vector>

using namespace parallax;

// Small maps keep the finite-difference check cheap: 2 heads of dim 2, window 4 on an 8x8 map.
using Shifted = WindowAttentionLayer<Shape<8, 8, 4>, 2, 4, 2, double>;
using Plain = WindowAttentionLayer<Shape<4, 8, 4>, 2, 4, 0, double>;
using Clamped = WindowAttentionLayer<Shape<4, 4, 6>, 3, 8, 4, double>;   // min(H, W) <= window: window 4, no shift
using Shifted9 = WindowAttentionLayer<Shape<12, 12, 4>, 1, 4, 2, double>;  // 3 x 3 windows: inner, edge and corner masks

TEST_CASE("WindowAttention: shapes and the clamp rule")
{
    static_assert(Layer<Shifted>);
    static_assert(LayerConfig<WindowAttention<3, 8, 4>, Shape<32, 32, 96>>);
    static_assert(Shifted::window == 4 && Shifted::shift == 2 && Shifted::windows == 4);
    static_assert(Clamped::window == 4 && Clamped::shift == 0 && Clamped::windows == 1);
    static_assert(WindowAttentionLayer<Shape<8, 24, 768>, 24, 8, 4>::shift == 0);   // 128x384 bottleneck: 8 <= 8
    static_assert(WindowAttentionLayer<Shape<56, 56, 192>, 6, 7, 3>::windows == 64);
    Shifted a;
    CHECK(parameter_count(a) == (3 * 4 * 4 + 3 * 4) + (4 * 4 + 4) + 49 * 2);
}

// The PyTorch module written out as loops: roll(-s), partition, attention with bias and mask, reverse, roll(+s).
template <class L>
std::vector<double> naive(L& layer, const Tensor<typename L::in_shape, double>& x)
{
    constexpr std::size_t H = L::height, W = L::width, C = L::channels, ws = L::window, s = L::shift, nh = L::heads;
    constexpr std::size_t d = C / nh;
    std::vector<double> out(x.size());
    for (std::size_t b = 0; b < x.batch(); ++b) {
        // qkv on every token
        std::vector<double> qkv(H * W * 3 * C);
        for (std::size_t t = 0; t < H * W; ++t)
            for (std::size_t o = 0; o < 3 * C; ++o) {
                double acc = layer.qkv.bias.value[o];
                for (std::size_t i = 0; i < C; ++i) acc += layer.qkv.weight.value(0, o, i) * x.sample(b)[t * C + i];
                qkv[t * 3 * C + o] = acc;
            }
        // label of a position on the shifted canvas
        auto band = [&](std::size_t v, std::size_t ext) { return v < ext - ws ? 0 : (v < ext - s ? 1 : 2); };
        std::vector<double> att(H * W * C, 0.0);
        for (std::size_t wr = 0; wr < H / ws; ++wr)
            for (std::size_t wc = 0; wc < W / ws; ++wc)
                for (std::size_t h = 0; h < nh; ++h)
                    for (std::size_t i = 0; i < ws * ws; ++i) {
                        const std::size_t ri = wr * ws + i / ws, ci = wc * ws + i % ws;
                        const std::size_t ti = ((ri + s) % H) * W + (ci + s) % W;
                        std::vector<double> logits(ws * ws);
                        for (std::size_t j = 0; j < ws * ws; ++j) {
                            const std::size_t rj = wr * ws + j / ws, cj = wc * ws + j % ws;
                            const std::size_t tj = ((rj + s) % H) * W + (cj + s) % W;
                            double dot = 0;
                            for (std::size_t e = 0; e < d; ++e) dot += qkv[ti * 3 * C + h * d + e] * qkv[tj * 3 * C + C + h * d + e];
                            const long dh = long(i / ws) - long(j / ws) + long(ws) - 1, dw = long(i % ws) - long(j % ws) + long(ws) - 1;
                            double bias = layer.relative_position_bias_table.value[std::size_t(dh * long(2 * ws - 1) + dw) * nh + h];
                            double m = 0;
                            if (s > 0 && (band(ri, H) * 3 + band(ci, W)) != (band(rj, H) * 3 + band(cj, W))) m = -100;
                            logits[j] = dot / std::sqrt(double(d)) + bias + m;
                        }
                        double mx = logits[0], sum = 0;
                        for (double v : logits) mx = std::max(mx, v);
                        for (double& v : logits) sum += (v = std::exp(v - mx));
                        for (std::size_t j = 0; j < ws * ws; ++j) {
                            const std::size_t rj = wr * ws + j / ws, cj = wc * ws + j % ws;
                            const std::size_t tj = ((rj + s) % H) * W + (cj + s) % W;
                            for (std::size_t e = 0; e < d; ++e) att[ti * C + h * d + e] += logits[j] / sum * qkv[tj * 3 * C + 2 * C + h * d + e];
                        }
                    }
        for (std::size_t t = 0; t < H * W; ++t)
            for (std::size_t o = 0; o < C; ++o) {
                double acc = layer.proj.bias.value[o];
                for (std::size_t i = 0; i < C; ++i) acc += layer.proj.weight.value(0, o, i) * att[t * C + i];
                out[b * H * W * C + t * C + o] = acc;
            }
    }
    return out;
}

template <class L>
void check_forward(std::uint64_t seed)
{
    Rng rng(seed);
    L layer;
    layer.init(rng);
    fill_normal(layer.relative_position_bias_table.value, rng, 0.0, 0.5);   // larger than init, so the bias matters
    fill_normal(layer.qkv.weight.value, rng, 0.0, 0.5);
    Tensor<typename L::in_shape, double> x(2), y;
    fill_normal(x, rng, 0.0, 1.0);
    typename L::Cache cache;
    Context ctx;
    layer.forward(x, y, cache, ctx);
    const auto ref = naive(layer, x);
    for (std::size_t i = 0; i < y.size(); ++i) REQUIRE(y[i] == doctest::Approx(ref[i]).epsilon(1e-10));
    // Same result on a thread pool.
    ThreadPool pool(2);
    Context pctx{Mode::eval, &pool};
    Tensor<typename L::in_shape, double> y2;
    layer.forward(x, y2, cache, pctx);
    for (std::size_t i = 0; i < y.size(); ++i) REQUIRE(y[i] == y2[i]);
}

TEST_CASE("WindowAttention: forward matches a naive loop")
{
    check_forward<Shifted>(1);
    check_forward<Plain>(2);
    check_forward<Clamped>(3);
    check_forward<Shifted9>(6);
}

TEST_CASE("WindowAttention: gradients match finite differences")
{
    Rng rng(4);
    Shifted layer;
    layer.init(rng);
    fill_normal(layer.relative_position_bias_table.value, rng, 0.0, 0.5);
    fill_normal(layer.qkv.weight.value, rng, 0.0, 0.5);
    Tensor<Shape<8, 8, 4>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    ThreadPool pool(2);
    Context ctx{Mode::train, &pool};
    const auto rep = grad_check(layer, x, ctx, 1e-6, 64);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-6);
}

TEST_CASE("WindowAttention: save/load round trip")
{
    Rng rng(5);
    Shifted a, b;
    a.init(rng);
    std::stringstream s;
    io::save_state(a, s);
    io::load_state(b, s, "memory");
    Tensor<Shape<8, 8, 4>, double> x(1), ya, yb;
    fill_normal(x, rng, 0.0, 1.0);
    Shifted::Cache c;
    Context ctx;
    a.forward(x, ya, c, ctx);
    b.forward(x, yb, c, ctx);
    for (std::size_t i = 0; i < ya.size(); ++i) CHECK(ya[i] == yb[i]);
}

// Head dim 2 in float leaves padding in every head row on SIMD targets (the copy-to-tile path); its
// forward and backward must match the double layer (whole-register rows) with the same weights.
TEST_CASE("WindowAttention: padded head rows (float, head dim 2) match the double layer")
{
    using F = WindowAttentionLayer<Shape<8, 8, 4>, 2, 4, 2, float>;
    Rng rng(7);
    Shifted d;
    d.init(rng);
    fill_normal(d.relative_position_bias_table.value, rng, 0.0, 0.5);
    fill_normal(d.qkv.weight.value, rng, 0.0, 0.5);
    F f;
    d.visit_parameters([&](std::string_view name, auto& pd) {
        f.visit_parameters([&](std::string_view n2, auto& pf) {
            if (n2 == name)
                for (std::size_t i = 0; i < pd.value.size(); ++i) pf.value[i] = float(pd.value[i]);
        });
    });
    Tensor<Shape<8, 8, 4>, double> xd(2), yd, dyd(2), dxd;
    fill_normal(xd, rng, 0.0, 1.0);
    fill_normal(dyd, rng, 0.0, 1.0);
    Tensor<Shape<8, 8, 4>, float> xf(2), yf, dyf(2), dxf;
    for (std::size_t i = 0; i < xd.size(); ++i) xf[i] = float(xd[i]), dyf[i] = float(dyd[i]);
    Shifted::Cache cd;
    F::Cache cf;
    Context ctx;
    d.forward(xd, yd, cd, ctx);
    f.forward(xf, yf, cf, ctx);
    d.backward(xd, yd, dyd, dxd, cd, ctx);
    f.backward(xf, yf, dyf, dxf, cf, ctx);
    for (std::size_t i = 0; i < yd.size(); ++i) {
        REQUIRE(double(yf[i]) == doctest::Approx(yd[i]).epsilon(1e-4).scale(1.0));
        REQUIRE(double(dxf[i]) == doctest::Approx(dxd[i]).epsilon(1e-4).scale(1.0));
    }
    for (std::size_t i = 0; i < d.relative_position_bias_table.grad.size(); ++i)
        REQUIRE(double(f.relative_position_bias_table.grad[i]) == doctest::Approx(d.relative_position_bias_table.grad[i]).epsilon(1e-4).scale(1.0));
}
