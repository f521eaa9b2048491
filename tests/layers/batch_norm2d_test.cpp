#include "parallax/layers/batch_norm2d.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"
#include "parallax/layers/relu.hpp"
#include "parallax/nets/sequential.hpp"
#include "golden.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

using namespace parallax;

using Img = Shape<3, 4, 5>;  // H 3, W 4, C 5
using BN = BatchNorm2dLayer<Img, double>;

namespace {
void randomise(BN& l, Rng& rng)
{
    fill_uniform(l.weight.value, rng, 0.5, 1.5);
    fill_normal(l.bias.value, rng, 0.0, 1.0);
    fill_normal(l.running_mean, rng, 0.0, 1.0);
    fill_uniform(l.running_var, rng, 0.5, 2.0);
}

struct Stats {
    std::vector<double> mean, var;  // biased
};
Stats naive_stats(const Tensor<Img, double>& x)
{
    Stats s{std::vector<double>(5, 0.0), std::vector<double>(5, 0.0)};
    const double n = double(x.batch() * 12);
    for (std::size_t b = 0; b < x.batch(); ++b)
        for (std::size_t h = 0; h < 3; ++h)
            for (std::size_t w = 0; w < 4; ++w)
                for (std::size_t c = 0; c < 5; ++c) s.mean[c] += x(b, h, w, c) / n;
    for (std::size_t b = 0; b < x.batch(); ++b)
        for (std::size_t h = 0; h < 3; ++h)
            for (std::size_t w = 0; w < 4; ++w)
                for (std::size_t c = 0; c < 5; ++c) s.var[c] += (x(b, h, w, c) - s.mean[c]) * (x(b, h, w, c) - s.mean[c]) / n;
    return s;
}
}  // namespace

TEST_CASE("BatchNorm2d: shapes, initial values and buffers")
{
    static_assert(Layer<BN>);
    static_assert(Layer<BatchNorm2dLayer<Shape<8, 8, 16>>>);
    static_assert(LayerConfig<BatchNorm2d, Shape<64, 64, 16>>);
    static_assert(std::is_same_v<BatchNorm2d::bind<Shape<2, 6, 3>>::out_shape, Shape<2, 6, 3>>);
    BN l;
    CHECK(parameter_count(l) == 10);
    for (std::size_t c = 0; c < 5; ++c) {
        CHECK(l.weight.value[c] == 1.0);
        CHECK(l.bias.value[c] == 0.0);
        CHECK(l.running_mean[c] == 0.0);
        CHECK(l.running_var[c] == 1.0);
    }
    CHECK(l.eps == doctest::Approx(1e-5));
    CHECK(l.momentum == doctest::Approx(0.1));
    std::vector<std::string> names;
    visit_buffers(l, [&](std::string_view n, auto&) { names.emplace_back(n); });
    CHECK(names == std::vector<std::string>{"running_mean", "running_var"});
}

TEST_CASE("BatchNorm2d: train forward and running update match a naive loop, then eval uses running stats")
{
    Rng rng(1);
    BN l;
    randomise(l, rng);
    const auto rm0 = l.running_mean, rv0 = l.running_var;
    Tensor<Img, double> x(3), y;
    fill_normal(x, rng, 1.5, 2.0);
    BN::Cache c;
    Context ctx{Mode::train};
    l.forward(x, y, c, ctx);
    const auto s = naive_stats(x);
    const double n = 3 * 12;
    for (std::size_t b = 0; b < 3; ++b)
        for (std::size_t h = 0; h < 3; ++h)
            for (std::size_t w = 0; w < 4; ++w)
                for (std::size_t ch = 0; ch < 5; ++ch) {
                    const double want = (x(b, h, w, ch) - s.mean[ch]) / std::sqrt(s.var[ch] + 1e-5) * l.weight.value[ch] + l.bias.value[ch];
                    CHECK(y(b, h, w, ch) == doctest::Approx(want).epsilon(1e-12));
                }
    for (std::size_t ch = 0; ch < 5; ++ch) {
        CHECK(l.running_mean[ch] == doctest::Approx(0.9 * rm0[ch] + 0.1 * s.mean[ch]).epsilon(1e-12));
        CHECK(l.running_var[ch] == doctest::Approx(0.9 * rv0[ch] + 0.1 * s.var[ch] * n / (n - 1)).epsilon(1e-12));
    }

    Context eval{Mode::eval};
    const auto rm1 = l.running_mean, rv1 = l.running_var;
    l.forward(x, y, c, eval);
    for (std::size_t ch = 0; ch < 5; ++ch) {
        CHECK(l.running_mean[ch] == rm1[ch]);  // eval leaves the buffers alone
        CHECK(l.running_var[ch] == rv1[ch]);
    }
    for (std::size_t b = 0; b < 3; ++b)
        for (std::size_t h = 0; h < 3; ++h)
            for (std::size_t w = 0; w < 4; ++w)
                for (std::size_t ch = 0; ch < 5; ++ch) {
                    const double want = (x(b, h, w, ch) - rm1[ch]) / std::sqrt(rv1[ch] + 1e-5) * l.weight.value[ch] + l.bias.value[ch];
                    CHECK(y(b, h, w, ch) == doctest::Approx(want).epsilon(1e-12));
                }

    // One value per channel cannot be normalised with batch statistics (PyTorch raises too).
    BatchNorm2dLayer<Shape<1, 1, 5>, double> tiny;
    Tensor<Shape<1, 1, 5>, double> one(1), out;
    BatchNorm2dLayer<Shape<1, 1, 5>, double>::Cache tc;
    CHECK_THROWS_AS(tiny.forward(one, out, tc, ctx), parallax::Error);
}

TEST_CASE("BatchNorm2d: gradients match finite differences in train and in eval mode")
{
    Rng rng(2);
    for (Mode mode : {Mode::train, Mode::eval}) {
        CAPTURE(mode == Mode::train);
        BN l;
        randomise(l, rng);
        Tensor<Img, double> x(2);
        fill_normal(x, rng, 0.5, 2.0);
        Context ctx{mode};
        auto rep = grad_check(l, x, ctx, 1e-6, 120);  // every input element, every parameter
        INFO(rep.worst);
        CHECK(rep.checked == 120 + 10);
        CHECK(rep.max_error < 1e-7);
    }
}

TEST_CASE("BatchNorm2d: a thread pool gives the same results up to rounding, and the same bits for the same pool")
{
    Rng rng(3);
    using L = BatchNorm2dLayer<Shape<32, 32, 24>, float>;
    L l;
    fill_uniform(l.weight.value, rng, 0.5f, 1.5f);
    Tensor<Shape<32, 32, 24>, float> x(8), dy(8), y1, y2, y3, dx1, dx2, dx3;
    fill_normal(x, rng, 1.f, 2.f);
    fill_normal(dy, rng, 0.f, 1.f);
    L::Cache c;
    ThreadPool pool(2);
    Context serial{Mode::train}, parallel{Mode::train, &pool};
    l.forward(x, y1, c, serial);
    l.backward(x, y1, dy, dx1, c, serial);
    l.forward(x, y2, c, parallel);
    l.backward(x, y2, dy, dx2, c, parallel);
    double worst = 0;
    for (std::size_t i = 0; i < y1.size(); ++i)
        worst = std::max({worst, std::abs(double(y1[i]) - double(y2[i])), std::abs(double(dx1[i]) - double(dx2[i]))});
    CHECK(worst < 1e-5);
    l.forward(x, y3, c, parallel);
    l.backward(x, y3, dy, dx3, c, parallel);
    bool same = true;
    for (std::size_t i = 0; i < y2.size(); ++i) same = same && y2[i] == y3[i] && dx2[i] == dx3[i];
    CHECK(same);
}

TEST_CASE("BatchNorm2d: save/load round trip includes the running statistics")
{
    Rng rng(4);
    BN a, b;
    randomise(a, rng);
    Tensor<Img, double> x(2), ya, yb;
    fill_normal(x, rng, 0.0, 1.0);
    BN::Cache c;
    Context train{Mode::train}, eval{Mode::eval};
    a.forward(x, ya, c, train);  // moves the running statistics
    std::stringstream s;
    io::save_state(a, s);
    CHECK(io::collect_state(a).size() == 4);
    io::load_state(b, s, "memory");
    for (std::size_t ch = 0; ch < 5; ++ch) {
        CHECK(b.running_mean[ch] == a.running_mean[ch]);
        CHECK(b.running_var[ch] == a.running_var[ch]);
    }
    a.forward(x, ya, c, eval);
    b.forward(x, yb, c, eval);
    for (std::size_t i = 0; i < ya.size(); ++i) CHECK(ya[i] == yb[i]);

    BatchNorm2dLayer<Shape<3, 4, 6>, double> other;
    std::stringstream s2;
    io::save_state(a, s2);
    CHECK_THROWS_WITH_AS(io::load_state(other, s2, "memory"), doctest::Contains("tensor 'weight' has shape (5)"), io::Error);
}

TEST_CASE("BatchNorm2d: inside Sequential the state is named as a PyTorch state_dict")
{
    using Net = SequentialLayer<Shape<4, 4, 3>, double, BatchNorm2d, ReLU, BatchNorm2d>;
    Net net;
    std::vector<std::string> names;
    for (const auto& r : io::collect_state(net)) names.push_back(r.name);
    CHECK(names == std::vector<std::string>{"0.weight", "0.bias", "2.weight", "2.bias", "0.running_mean", "0.running_var",
                                            "2.running_mean", "2.running_var"});
    Tensor<Shape<4, 4, 3>, double> x(2);
    Rng rng(5);
    fill_normal(x, rng, 0.0, 1.0);
    Context ctx{Mode::train};
    auto rep = grad_check(net, x, ctx);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-6);
}

TEST_CASE("BatchNorm2d: golden values from PyTorch, a train step then eval (scripts/make_golden_norms.py)")
{
    const auto g = golden::load(PARALLAX_TEST_DATA_DIR "/golden_batch_norm2d.txt");
    using L = BatchNorm2dLayer<Shape<3, 5, 4>, float>;  // the script's N 2, H 3, W 5, C 4, stored NHWC
    L l;
    auto put = [&](auto& t, const char* name) {
        const auto& e = g.at(name);
        REQUIRE(e.values.size() == t.size());
        for (std::size_t i = 0; i < t.size(); ++i) t[i] = float(e.values[i]);
    };
    put(l.weight.value, "weight");
    put(l.bias.value, "bias");
    put(l.running_mean, "running_mean0");
    put(l.running_var, "running_var0");
    Tensor<Shape<3, 5, 4>, float> x(2), y, dy(2), dx;
    L::Cache c;

    Context train{Mode::train};
    put(x, "train_x");
    put(dy, "train_dy");
    l.forward(x, y, c, train);
    l.backward(x, y, dy, dx, c, train);
    golden::check_close(y.data(), g.at("train_y"), 1e-5);
    golden::check_close(dx.data(), g.at("train_dx"), 1e-5);
    golden::check_close(l.weight.grad.data(), g.at("train_dweight"), 1e-5);
    golden::check_close(l.bias.grad.data(), g.at("train_dbias"), 1e-5);
    golden::check_close(l.running_mean.data(), g.at("running_mean1"), 1e-5);
    golden::check_close(l.running_var.data(), g.at("running_var1"), 1e-5);

    Context eval{Mode::eval};
    zero_grad(l);
    put(x, "eval_x");
    put(dy, "eval_dy");
    l.forward(x, y, c, eval);
    l.backward(x, y, dy, dx, c, eval);
    golden::check_close(y.data(), g.at("eval_y"), 1e-5);
    golden::check_close(dx.data(), g.at("eval_dx"), 1e-5);
    golden::check_close(l.weight.grad.data(), g.at("eval_dweight"), 1e-5);
    golden::check_close(l.bias.grad.data(), g.at("eval_dbias"), 1e-5);
}
