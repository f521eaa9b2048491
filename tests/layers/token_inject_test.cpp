#include "parallax/layers/token_inject.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "round_trip.hpp"

#include <cmath>

using namespace parallax;
using Token = TokenInjectLayer<Shape<2, 2, 5>, double>;

// Fixes the direction so the layer is unary for grad_check and the round trip.
template <int Direction>
struct TokenAt {
    using in_shape = Shape<2, 2, 5>;
    using out_shape = Shape<2, 2, 5>;
    using value_type = double;
    Token token;
    using Cache = Token::Cache;
    void forward(const Tensor<in_shape, double>& x, Tensor<out_shape, double>& y, Cache& c, Context& ctx) const
    {
        token.forward(x, double(Direction), y, c, ctx);
    }
    void backward(const Tensor<in_shape, double>& x, const Tensor<out_shape, double>& y, const Tensor<out_shape, double>& dy,
                  Tensor<in_shape, double>& dx, Cache& c, Context& ctx)
    {
        token.backward(x, y, dy, dx, c, ctx);
    }
    template <class F>
    void visit_parameters(F&& f) { token.visit_parameters(f); }
};

TEST_CASE("TokenInject: shapes and names")
{
    static_assert(Layer<TokenAt<1>>);
    static_assert(std::is_same_v<Token::with_token, Shape<2, 2, 6>>);
    Token t;
    CHECK(parameter_count(t) == 5 * 6 + 2 * 5);
    std::vector<std::string> names;
    t.visit_parameters([&](std::string_view n, auto&) { names.emplace_back(n); });
    CHECK(names == std::vector<std::string>{"merge.weight", "norm.weight", "norm.bias"});
}

TEST_CASE("TokenInject: forward is LN(W_x x + direction * w_last)")
{
    Rng rng(1);
    Token t;
    fill_normal(t.merge.weight.value, rng, 0.0, 1.0);
    fill_normal(t.norm.bias.value, rng, 0.0, 1.0);
    Tensor<Shape<2, 2, 5>, double> x(2), y0, y1;
    fill_normal(x, rng, 0.0, 1.0);
    Token::Cache c;
    Context ctx;
    t.forward(x, 0.0, y0, c, ctx);
    t.forward(x, 1.0, y1, c, ctx);
    for (std::size_t r = 0; r < 8; ++r)
        for (int dir = 0; dir < 2; ++dir) {
            double m[5], mean = 0, var = 0;
            for (std::size_t o = 0; o < 5; ++o) {
                m[o] = dir * t.merge.weight.value(0, o, 5);
                for (std::size_t i = 0; i < 5; ++i) m[o] += t.merge.weight.value(0, o, i) * x[r * 5 + i];
                mean += m[o] / 5;
            }
            for (double v : m) var += (v - mean) * (v - mean) / 5;
            for (std::size_t o = 0; o < 5; ++o) {
                const double want = (m[o] - mean) / std::sqrt(var + 1e-5) + t.norm.bias.value[o];
                CHECK((dir ? y1 : y0)[r * 5 + o] == doctest::Approx(want).epsilon(1e-10));
            }
        }
}

TEST_CASE("TokenInject: gradients match finite differences")
{
    Rng rng(2);
    Tensor<Shape<2, 2, 5>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    Context ctx;
    TokenAt<1> t;
    fill_normal(t.token.merge.weight.value, rng, 0.0, 1.0);
    const auto rep = grad_check(t, x, ctx);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-6);
    TokenAt<0> t0;
    fill_normal(t0.token.merge.weight.value, rng, 0.0, 1.0);
    const auto rep0 = grad_check(t0, x, ctx);
    CHECK(rep0.max_error < 1e-6);
}

TEST_CASE("TokenInject: save/load round trip")
{
    Rng rng(3);
    TokenAt<1> t;
    fill_normal(t.token.merge.weight.value, rng, 0.0, 1.0);
    Tensor<Shape<2, 2, 5>, double> x(1);
    fill_normal(x, rng, 0.0, 1.0);
    check_round_trip(t, x, [](TokenAt<1>& l, const auto& in) {
        Tensor<Shape<2, 2, 5>, double> y;
        Token::Cache c;
        Context ctx;
        l.forward(in, y, c, ctx);
        return y;
    });
}
