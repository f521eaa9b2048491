#include "parallax/layers/max_pool2d.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <sstream>

using namespace parallax;

using Pool2 = MaxPool2dLayer<Shape<6, 8, 3>, 2, 2, double>;
using Overlap = MaxPool2dLayer<Shape<7, 6, 2>, 3, 2, double>;  // windows share a row and a column
using Odd = MaxPool2dLayer<Shape<5, 7, 4>, 2, 2, double>;      // floor mode drops the last row and column

// The definition of torch.nn.MaxPool2d on (b, h, w, c) indices, returning the max and its offset.
template <class L>
void naive_pool(const Tensor<typename L::in_shape, double>& x, std::vector<double>& y, std::vector<std::size_t>& arg)
{
    using S = typename L::in_shape;
    constexpr std::size_t W = S::dim(1), C = S::dim(2), Ho = L::out_height, Wo = L::out_width, K = L::kernel;
    y.assign(x.batch() * Ho * Wo * C, 0.0);
    arg.assign(y.size(), 0);
    for (std::size_t b = 0; b < x.batch(); ++b)
        for (std::size_t oh = 0; oh < Ho; ++oh)
            for (std::size_t ow = 0; ow < Wo; ++ow)
                for (std::size_t c = 0; c < C; ++c) {
                    double best = -std::numeric_limits<double>::infinity();
                    std::size_t where = 0;
                    bool first = true;
                    for (std::size_t kh = 0; kh < K; ++kh)
                        for (std::size_t kw = 0; kw < K; ++kw) {
                            const std::size_t ih = oh * L::stride + kh, iw = ow * L::stride + kw;
                            const double v = x(b, ih, iw, c);
                            if (first || v > best || std::isnan(v)) {
                                best = v;
                                where = (ih * W + iw) * C + c;
                                first = false;
                            }
                        }
                    const std::size_t o = ((b * Ho + oh) * Wo + ow) * C + c;
                    y[o] = best;
                    arg[o] = where;
                }
}

template <class L>
void check_forward(std::uint64_t seed)
{
    Rng rng(seed);
    Tensor<typename L::in_shape, double> x(3);
    fill_normal(x, rng, 0.0, 1.0);
    // Plant ties: a few windows hold a repeated value so the first-max rule decides.
    for (std::size_t i = 0; i + 5 < x.size(); i += 7) x[i + 5] = x[i];
    L l;
    typename L::Cache c;
    Tensor<typename L::out_shape, double> y;
    Context ctx;
    l.forward(x, y, c, ctx);
    std::vector<double> ry;
    std::vector<std::size_t> ra;
    naive_pool<L>(x, ry, ra);
    REQUIRE(y.size() == ry.size());
    for (std::size_t i = 0; i < y.size(); ++i) {
        CHECK(y[i] == ry[i]);
        CHECK(c.argmax[i] == ra[i]);
    }
}

TEST_CASE("MaxPool2d: shapes")
{
    static_assert(Layer<Pool2> && Layer<Overlap> && Layer<Odd>);
    static_assert(LayerConfig<MaxPool2d<2>, Shape<64, 64, 56>>);
    static_assert(std::is_same_v<MaxPool2d<2>::bind<Shape<64, 64, 56>>::out_shape, Shape<32, 32, 56>>);
    static_assert(std::is_same_v<Overlap::out_shape, Shape<3, 2, 2>>);  // (7 - 3) / 2 + 1, (6 - 3) / 2 + 1
    static_assert(std::is_same_v<Odd::out_shape, Shape<2, 3, 4>>);
    Pool2 p;
    CHECK(parameter_count(p) == 0);
}

TEST_CASE("MaxPool2d: forward matches a naive loop, ties go to the first maximum")
{
    check_forward<Pool2>(1);
    check_forward<Overlap>(2);
    check_forward<Odd>(3);

    // A constant window: PyTorch routes the whole gradient to its first element (kh = kw = 0).
    using Tiny = MaxPool2dLayer<Shape<2, 2, 1>, 2, 2, double>;
    Tiny l;
    Tiny::Cache c;
    Tensor<Shape<2, 2, 1>, double> x(1), dx;
    x.fill(0.5);
    Tensor<Shape<1, 1, 1>, double> y, dy(1);
    dy[0] = 3.0;
    Context ctx;
    l.forward(x, y, c, ctx);
    l.backward(x, y, dy, dx, c, ctx);
    CHECK(y[0] == 0.5);
    CHECK(dx[0] == 3.0);
    CHECK(dx[1] == 0.0);
    CHECK(dx[2] == 0.0);
    CHECK(dx[3] == 0.0);
    // A NaN in the window wins, as in PyTorch.
    x[2] = std::numeric_limits<double>::quiet_NaN();
    l.forward(x, y, c, ctx);
    CHECK(std::isnan(y[0]));
    CHECK(c.argmax[0] == 2);
}

TEST_CASE("MaxPool2d: gradients match finite differences")
{
    Rng rng(4);
    Context ctx;
    auto run = [&](auto layer) {
        using L = decltype(layer);
        Tensor<typename L::in_shape, double> x(2);
        fill_normal(x, rng, 0.0, 1.0);
        const auto rep = grad_check(layer, x, ctx, 1e-6, 400);
        INFO(rep.worst);
        CHECK(rep.max_error < 1e-7);
    };
    run(Pool2{});
    run(Overlap{});
    run(Odd{});
}

TEST_CASE("MaxPool2d: backward with a thread pool equals the serial one")
{
    using Big = MaxPool2dLayer<Shape<16, 16, 8>, 3, 2, double>;
    Rng rng(5);
    Tensor<Big::in_shape, double> x(5), dx1, dx2;
    fill_normal(x, rng, 0.0, 1.0);
    Tensor<Big::out_shape, double> y, dy(5);
    fill_normal(dy, rng, 0.0, 1.0);
    Big l;
    Big::Cache c;
    Context serial;
    l.forward(x, y, c, serial);
    l.backward(x, y, dy, dx1, c, serial);
    ThreadPool pool(2);
    Context par;
    par.pool = &pool;
    l.forward(x, y, c, par);
    l.backward(x, y, dy, dx2, c, par);
    for (std::size_t i = 0; i < dx1.size(); ++i) CHECK(dx1[i] == dx2[i]);
}

TEST_CASE("MaxPool2d: save/load round trip")
{
    // No parameters: the state is empty, and it round-trips as such.
    Pool2 a, b;
    std::stringstream s;
    io::save_state(a, s);
    CHECK(io::collect_state(a).empty());
    io::load_state(b, s, "memory");
    CHECK(s.peek() == std::char_traits<char>::eof());
}
