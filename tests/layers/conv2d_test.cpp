#include "parallax/layers/conv2d.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"
#include "backward_parameters_check.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

using namespace parallax;

using Pad1 = Conv2dLayer<Shape<6, 5, 3>, 4, 3, 1, 1, true, double>;       // 3x3 "same"
using Stride2 = Conv2dLayer<Shape<7, 6, 2>, 3, 3, 2, 1, false, double>;   // strided, no bias
using Patch = Conv2dLayer<Shape<6, 6, 3>, 5, 2, 2, 0, true, double>;      // Swin patch embed
using Point = Conv2dLayer<Shape<4, 3, 5>, 6, 1, 1, 0, true, double>;      // 1x1: straight GEMM

// The definition of torch.nn.Conv2d, written out on (b, h, w, c) indices.
template <class L>
std::vector<double> naive_forward(const L& l, const Tensor<typename L::in_shape, typename L::value_type>& x)
{
    constexpr std::size_t H = L::height, W = L::width, C = L::in_channels, K = L::kernel;
    constexpr std::size_t Ho = L::out_height, Wo = L::out_width, O = L::out_channels;
    std::vector<double> y(x.batch() * Ho * Wo * O);
    for (std::size_t b = 0; b < x.batch(); ++b)
        for (std::size_t oh = 0; oh < Ho; ++oh)
            for (std::size_t ow = 0; ow < Wo; ++ow)
                for (std::size_t o = 0; o < O; ++o) {
                    double acc = L::has_bias ? double(l.bias.value[o]) : 0.0;
                    for (std::size_t kh = 0; kh < K; ++kh)
                        for (std::size_t kw = 0; kw < K; ++kw) {
                            const long ih = long(oh * L::stride + kh) - long(L::padding);
                            const long iw = long(ow * L::stride + kw) - long(L::padding);
                            if (ih < 0 || iw < 0 || ih >= long(H) || iw >= long(W)) continue;
                            for (std::size_t c = 0; c < C; ++c)
                                acc += double(l.weight.value(0, o, kh, kw, c)) * double(x(b, std::size_t(ih), std::size_t(iw), c));
                        }
                    y[((b * Ho + oh) * Wo + ow) * O + o] = acc;
                }
    return y;
}

// The same loops, transposed: d/dx and d/dw of sum(y * dy).
template <class L>
void naive_backward(const L& l, const Tensor<typename L::in_shape, typename L::value_type>& x,
                    const Tensor<typename L::out_shape, typename L::value_type>& dy, std::vector<double>& dx,
                    std::vector<double>& dw, std::vector<double>& db)
{
    constexpr std::size_t H = L::height, W = L::width, C = L::in_channels, K = L::kernel;
    constexpr std::size_t Ho = L::out_height, Wo = L::out_width, O = L::out_channels;
    dx.assign(x.size(), 0.0);
    dw.assign(O * K * K * C, 0.0);
    db.assign(O, 0.0);
    for (std::size_t b = 0; b < x.batch(); ++b)
        for (std::size_t oh = 0; oh < Ho; ++oh)
            for (std::size_t ow = 0; ow < Wo; ++ow)
                for (std::size_t o = 0; o < O; ++o) {
                    const double g = dy(b, oh, ow, o);
                    db[o] += g;
                    for (std::size_t kh = 0; kh < K; ++kh)
                        for (std::size_t kw = 0; kw < K; ++kw) {
                            const long ih = long(oh * L::stride + kh) - long(L::padding);
                            const long iw = long(ow * L::stride + kw) - long(L::padding);
                            if (ih < 0 || iw < 0 || ih >= long(H) || iw >= long(W)) continue;
                            for (std::size_t c = 0; c < C; ++c) {
                                const std::size_t xi = ((b * H + std::size_t(ih)) * W + std::size_t(iw)) * C + c;
                                dx[xi] += g * double(l.weight.value(0, o, kh, kw, c));
                                dw[((o * K + kh) * K + kw) * C + c] += g * double(x[xi]);
                            }
                        }
                }
}

template <class L>
void check_forward(std::uint64_t seed, std::size_t batch)
{
    Rng rng(seed);
    L l;
    l.init(rng);
    Tensor<typename L::in_shape, double> x(batch);
    fill_normal(x, rng, 0.0, 1.0);
    Tensor<typename L::out_shape, double> y;
    typename L::Cache c;
    Context ctx;
    l.forward(x, y, c, ctx);
    REQUIRE(y.batch() == batch);
    const auto ref = naive_forward(l, x);
    for (std::size_t i = 0; i < y.size(); ++i) CHECK(y[i] == doctest::Approx(ref[i]).epsilon(1e-12));
}

template <class L>
void check_gradients(std::uint64_t seed, std::size_t batch)
{
    Rng rng(seed);
    L l;
    l.init(rng);
    Tensor<typename L::in_shape, double> x(batch);
    fill_normal(x, rng, 0.0, 1.0);
    Context ctx;
    const auto rep = grad_check(l, x, ctx);
    INFO(rep.worst);
    CHECK(rep.checked > 0);
    CHECK(rep.max_error < 1e-7);
}

TEST_CASE("Conv2d: shapes")
{
    static_assert(Layer<Pad1> && Layer<Stride2> && Layer<Patch> && Layer<Point>);
    static_assert(LayerConfig<Conv2d<56, 3, 1, 1>, Shape<64, 64, 3>>);
    static_assert(std::is_same_v<Pad1::out_shape, Shape<6, 5, 4>>);
    static_assert(std::is_same_v<Stride2::out_shape, Shape<4, 3, 3>>);   // (7 + 2 - 3) / 2 + 1 = 4, (6 + 2 - 3) / 2 + 1 = 3
    static_assert(std::is_same_v<Patch::out_shape, Shape<3, 3, 5>>);
    static_assert(std::is_same_v<Conv2d<96, 2, 2>::bind<Shape<64, 64, 3>>::out_shape, Shape<32, 32, 96>>);
    static_assert(std::is_same_v<Conv2d<8, 5>::bind<Shape<5, 9, 1>>::out_shape, Shape<1, 5, 8>>);  // the kernel exactly fits
    Pad1 a;
    CHECK(parameter_count(a) == 4 * 3 * 3 * 3 + 4);
    Stride2 b;
    CHECK(parameter_count(b) == 3 * 3 * 3 * 2);
    // PyTorch's default init: U(+-1/sqrt(fan_in)), fan_in = In * K * K = 27.
    Rng rng(9);
    a.init(rng);
    const double bound = 1.0 / std::sqrt(27.0);
    double lo = 1, hi = -1;
    for (double v : a.weight.value) lo = std::min(lo, v), hi = std::max(hi, v);
    CHECK(lo >= -bound);
    CHECK(hi <= bound);
    CHECK(hi - lo > bound);  // it is spread over the interval, not stuck at 0
}

TEST_CASE("Conv2d: forward matches a naive loop")
{
    check_forward<Pad1>(1, 3);
    check_forward<Stride2>(2, 2);
    check_forward<Patch>(3, 2);
    check_forward<Point>(4, 2);

    // An empty batch is a no-op, not a crash.
    Pad1 l;
    Pad1::Cache c;
    Context ctx;
    Tensor<Pad1::in_shape, double> x(0), dx;
    Tensor<Pad1::out_shape, double> y, dy(0);
    l.forward(x, y, c, ctx);
    l.backward(x, y, dy, dx, c, ctx);
    CHECK(y.batch() == 0);
    CHECK(dx.batch() == 0);
}

TEST_CASE("Conv2d: blocks, threads and the 1x1 path agree with naive loops at a larger size")
{
    // 32 x 128 x 64 is several blocks of padded input rows for two images, stride 1 (dx: the flipped
    // kernel) and stride 2 (dx: col2im); 8 outputs is the one-register-wide GEMM path.
    using Big = Conv2dLayer<Shape<32, 128, 64>, 8, 3, 1, 1, true, double>;
    using BigStrided = Conv2dLayer<Shape<32, 128, 64>, 8, 3, 2, 1, true, double>;
    using BigPoint = Conv2dLayer<Shape<16, 16, 24>, 40, 1, 1, 0, false, double>;
    static_assert(detail::conv2d_block_rows(Big::geometry, 64, 1) < 64, "the test must span several blocks");
    static_assert(detail::conv2d_block_rows(BigStrided::geometry, 32, 1) < 32, "the test must span several blocks");
    auto run = [](auto& l, std::uint64_t seed) {
        using L = std::remove_cvref_t<decltype(l)>;
        Rng rng(seed);
        l.init(rng);
        Tensor<typename L::in_shape, double> x(2);
        fill_normal(x, rng, 0.0, 1.0);
        Tensor<typename L::out_shape, double> y, dy(2);
        fill_normal(dy, rng, 0.0, 1.0);
        std::vector<double> rdx, rdw, rdb;
        naive_backward(l, x, dy, rdx, rdw, rdb);
        const auto ry = naive_forward(l, x);
        ThreadPool pool(2);
        for (ThreadPool* p : {static_cast<ThreadPool*>(nullptr), &pool}) {
            Context ctx;
            ctx.pool = p;
            typename L::Cache c;
            Tensor<typename L::in_shape, double> dx;
            zero_grad(l);
            l.forward(x, y, c, ctx);
            l.backward(x, y, dy, dx, c, ctx);
            double ey = 0, edx = 0, edw = 0, edb = 0;
            for (std::size_t i = 0; i < y.size(); ++i) ey = std::max(ey, std::abs(y[i] - ry[i]));
            for (std::size_t i = 0; i < dx.size(); ++i) edx = std::max(edx, std::abs(dx[i] - rdx[i]));
            for (std::size_t i = 0; i < rdw.size(); ++i) edw = std::max(edw, std::abs(l.weight.grad[i] - rdw[i]));
            if constexpr (L::has_bias)
                for (std::size_t i = 0; i < rdb.size(); ++i) edb = std::max(edb, std::abs(l.bias.grad[i] - rdb[i]));
            CHECK(ey < 1e-10);
            CHECK(edx < 1e-10);
            CHECK(edw < 1e-9);
            CHECK(edb < 1e-9);
        }
    };
    Big big;
    run(big, 5);
    BigStrided strided;
    run(strided, 7);
    BigPoint point;
    run(point, 6);
}

TEST_CASE("Conv2d: gradients match finite differences")
{
    check_gradients<Pad1>(11, 2);
    check_gradients<Stride2>(12, 2);
    check_gradients<Patch>(13, 1);
    check_gradients<Point>(14, 2);
}

TEST_CASE("Conv2d: backward_parameters accumulates backward's parameter gradients, bit for bit")
{
    auto run = [](auto layer, std::uint64_t seed) {
        using L = decltype(layer);
        Rng rng(seed);
        layer.init(rng);
        Tensor<typename L::in_shape, double> x(2);
        fill_normal(x, rng, 0.0, 1.0);
        check_backward_parameters(layer, x, Context{});
    };
    run(Pad1{}, 21);
    run(Stride2{}, 22);
    run(Patch{}, 23);
    run(Point{}, 24);
}

TEST_CASE("Conv2d: save/load round trip")
{
    Rng rng(21);
    Pad1 a, b;
    a.init(rng);
    std::stringstream s;
    io::save_state(a, s);
    io::load_state(b, s, "memory");
    Tensor<Shape<6, 5, 3>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    Tensor<Shape<6, 5, 4>, double> ya, yb;
    Pad1::Cache c;
    Context ctx;
    a.forward(x, ya, c, ctx);
    b.forward(x, yb, c, ctx);
    for (std::size_t i = 0; i < ya.size(); ++i) CHECK(ya[i] == yb[i]);

    // Same parameter count, other kernel layout: refused by shape, naming the tensor.
    Conv2dLayer<Shape<6, 5, 3>, 4, 1, 1, 0, true, double> other;
    std::stringstream s2;
    io::save_state(a, s2);
    CHECK_THROWS_WITH_AS(io::load_state(other, s2, "memory"), doctest::Contains("tensor 'weight' has shape (4, 3, 3, 3)"),
                         io::Error);
}

namespace {

// One golden case into a layer of matching type: OIHW -> OHWI for the kernel, NCHW -> NHWC for images.
template <class L>
void check_golden(const nlohmann::json& cs, double tol)
{
    using T = typename L::value_type;
    constexpr std::size_t H = L::height, W = L::width, C = L::in_channels, K = L::kernel;
    constexpr std::size_t Ho = L::out_height, Wo = L::out_width, O = L::out_channels;
    INFO(cs.at("name").get<std::string>());
    REQUIRE(cs.at("height") == H);
    REQUIRE(cs.at("width") == W);
    REQUIRE(cs.at("in_channels") == C);
    REQUIRE(cs.at("out_channels") == O);
    REQUIRE(cs.at("kernel") == K);
    REQUIRE(cs.at("stride") == L::stride);
    REQUIRE(cs.at("padding") == L::padding);
    REQUIRE(cs.at("bias") == L::has_bias);
    REQUIRE(cs.at("out_height") == Ho);
    REQUIRE(cs.at("out_width") == Wo);
    const std::size_t n = cs.at("batch");
    const auto xs = cs.at("x_nchw").get<std::vector<double>>(), ws = cs.at("weight_oihw").get<std::vector<double>>();
    const auto ys = cs.at("y_nchw").get<std::vector<double>>(), rs = cs.at("r_nchw").get<std::vector<double>>();
    const auto dxs = cs.at("dx_nchw").get<std::vector<double>>(), dws = cs.at("dweight_oihw").get<std::vector<double>>();
    REQUIRE(xs.size() == n * H * W * C);
    REQUIRE(ws.size() == O * K * K * C);
    REQUIRE(ys.size() == n * Ho * Wo * O);

    L l;
    auto nchw = [](std::size_t b, std::size_t c, std::size_t h, std::size_t w, std::size_t Cn, std::size_t Hn, std::size_t Wn) {
        return ((b * Cn + c) * Hn + h) * Wn + w;
    };
    for (std::size_t o = 0; o < O; ++o)
        for (std::size_t kh = 0; kh < K; ++kh)
            for (std::size_t kw = 0; kw < K; ++kw)
                for (std::size_t c = 0; c < C; ++c) l.weight.value(0, o, kh, kw, c) = T(ws[nchw(o, c, kh, kw, C, K, K)]);
    if constexpr (L::has_bias) {
        const auto bs = cs.at("bias_values").get<std::vector<double>>();
        for (std::size_t o = 0; o < O; ++o) l.bias.value[o] = T(bs[o]);
    }
    Tensor<typename L::in_shape, T> x(n), dx;
    Tensor<typename L::out_shape, T> y, r(n);
    for (std::size_t b = 0; b < n; ++b)
        for (std::size_t h = 0; h < H; ++h)
            for (std::size_t w = 0; w < W; ++w)
                for (std::size_t c = 0; c < C; ++c) x(b, h, w, c) = T(xs[nchw(b, c, h, w, C, H, W)]);
    for (std::size_t b = 0; b < n; ++b)
        for (std::size_t h = 0; h < Ho; ++h)
            for (std::size_t w = 0; w < Wo; ++w)
                for (std::size_t o = 0; o < O; ++o) r(b, h, w, o) = T(rs[nchw(b, o, h, w, O, Ho, Wo)]);

    typename L::Cache cache;
    Context ctx;
    l.forward(x, y, cache, ctx);
    l.backward(x, y, r, dx, cache, ctx);
    auto near = [tol](double got, double want) { return std::abs(got - want) <= tol * std::max(1.0, std::abs(want)); };
    std::size_t bad = 0;
    for (std::size_t b = 0; b < n; ++b)
        for (std::size_t h = 0; h < Ho; ++h)
            for (std::size_t w = 0; w < Wo; ++w)
                for (std::size_t o = 0; o < O; ++o) bad += !near(y(b, h, w, o), ys[nchw(b, o, h, w, O, Ho, Wo)]);
    CHECK(bad == 0);
    bad = 0;
    for (std::size_t b = 0; b < n; ++b)
        for (std::size_t h = 0; h < H; ++h)
            for (std::size_t w = 0; w < W; ++w)
                for (std::size_t c = 0; c < C; ++c) bad += !near(dx(b, h, w, c), dxs[nchw(b, c, h, w, C, H, W)]);
    CHECK(bad == 0);
    bad = 0;
    for (std::size_t o = 0; o < O; ++o)
        for (std::size_t kh = 0; kh < K; ++kh)
            for (std::size_t kw = 0; kw < K; ++kw)
                for (std::size_t c = 0; c < C; ++c) bad += !near(l.weight.grad(0, o, kh, kw, c), dws[nchw(o, c, kh, kw, C, K, K)]);
    CHECK(bad == 0);
    if constexpr (L::has_bias) {
        const auto dbs = cs.at("dbias").get<std::vector<double>>();
        bad = 0;
        for (std::size_t o = 0; o < O; ++o) bad += !near(l.bias.grad[o], dbs[o]);
        CHECK(bad == 0);
    }
}

template <class T>
void check_all_golden(double tol)
{
    std::ifstream f(PARALLAX_TEST_DATA_DIR "/conv2d_golden.json");
    REQUIRE(f.good());
    const auto j = nlohmann::json::parse(f);
    REQUIRE(j.at("format") == "parallax-conv2d-golden-v1");
    const auto& cases = j.at("cases");
    REQUIRE(cases.size() == 4);
    check_golden<Conv2dLayer<Shape<6, 5, 3>, 4, 3, 1, 1, true, T>>(cases[0], tol);
    check_golden<Conv2dLayer<Shape<7, 6, 2>, 3, 3, 2, 1, false, T>>(cases[1], tol);
    check_golden<Conv2dLayer<Shape<6, 6, 3>, 5, 2, 2, 0, true, T>>(cases[2], tol);
    check_golden<Conv2dLayer<Shape<4, 3, 5>, 6, 1, 1, 0, true, T>>(cases[3], tol);
}

}  // namespace

TEST_CASE("Conv2d: matches PyTorch (scripts/make_golden_conv.py)")
{
    check_all_golden<float>(1e-5);
    check_all_golden<double>(1e-12);
}
