#include "parallax/layers/skip_concat.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "round_trip.hpp"

using namespace parallax;
using Skip = SkipConcatLayer<Shape<2, 3, 4>, double>;

// SkipConcat is binary; this adapter makes (decoder, skip) one input so grad_check and the round trip apply.
struct SkipAsLayer {
    using in_shape = Shape<2, 2, 3, 4>;   // [decoder, skip]
    using out_shape = Shape<2, 3, 4>;
    using value_type = double;
    Skip skip;
    struct Cache {
        Skip::Cache c;
        Tensor<Shape<2, 3, 4>, double> dec, sk, ddec, dsk;
    };
    void split(const Tensor<in_shape, double>& x, Cache& c) const
    {
        c.dec.resize(x.batch());
        c.sk.resize(x.batch());
        for (std::size_t b = 0; b < x.batch(); ++b) {
            std::copy_n(x.sample(b), 24, c.dec.sample(b));
            std::copy_n(x.sample(b) + 24, 24, c.sk.sample(b));
        }
    }
    void forward(const Tensor<in_shape, double>& x, Tensor<out_shape, double>& y, Cache& c, Context& ctx) const
    {
        split(x, c);
        skip.forward(c.dec, c.sk, y, c.c, ctx);
    }
    void backward(const Tensor<in_shape, double>& x, const Tensor<out_shape, double>& y, const Tensor<out_shape, double>& dy,
                  Tensor<in_shape, double>& dx, Cache& c, Context& ctx)
    {
        skip.backward(y, dy, c.ddec, c.dsk, c.c, ctx);
        dx.resize(x.batch());
        for (std::size_t b = 0; b < x.batch(); ++b) {
            std::copy_n(c.ddec.sample(b), 24, dx.sample(b));
            std::copy_n(c.dsk.sample(b), 24, dx.sample(b) + 24);
        }
    }
    template <class F>
    void visit_parameters(F&& f) { skip.visit_parameters(f); }
};

TEST_CASE("SkipConcat: shapes")
{
    static_assert(Layer<SkipAsLayer>);
    static_assert(std::is_same_v<Skip::cat_shape, Shape<2, 3, 8>>);
    Skip s;
    CHECK(parameter_count(s) == 4 * 8 + 4);
}

TEST_CASE("SkipConcat: forward is Linear([decoder, skip])")
{
    Rng rng(1);
    Skip s;
    fill_normal(s.linear.weight.value, rng, 0.0, 1.0);
    fill_normal(s.linear.bias.value, rng, 0.0, 1.0);
    Tensor<Shape<2, 3, 4>, double> dec(2), sk(2), y;
    fill_normal(dec, rng, 0.0, 1.0);
    fill_normal(sk, rng, 0.0, 1.0);
    Skip::Cache c;
    Context ctx;
    s.forward(dec, sk, y, c, ctx);
    for (std::size_t r = 0; r < 12; ++r)
        for (std::size_t o = 0; o < 4; ++o) {
            double acc = s.linear.bias.value[o];
            for (std::size_t i = 0; i < 4; ++i) acc += s.linear.weight.value(0, o, i) * dec[r * 4 + i];      // decoder first
            for (std::size_t i = 0; i < 4; ++i) acc += s.linear.weight.value(0, o, 4 + i) * sk[r * 4 + i];   // then the skip
            CHECK(y[r * 4 + o] == doctest::Approx(acc).epsilon(1e-12));
        }
}

TEST_CASE("SkipConcat: gradients match finite differences")
{
    Rng rng(2);
    SkipAsLayer s;
    fill_normal(s.skip.linear.weight.value, rng, 0.0, 1.0);
    Tensor<SkipAsLayer::in_shape, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    Context ctx;
    const auto rep = grad_check(s, x, ctx);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-7);
}

TEST_CASE("SkipConcat: save/load round trip")
{
    Rng rng(3);
    SkipAsLayer s;
    fill_normal(s.skip.linear.weight.value, rng, 0.0, 1.0);
    Tensor<SkipAsLayer::in_shape, double> x(1);
    fill_normal(x, rng, 0.0, 1.0);
    check_round_trip(s, x, [](SkipAsLayer& l, const auto& in) {
        Tensor<SkipAsLayer::out_shape, double> y;
        SkipAsLayer::Cache c;
        Context ctx;
        l.forward(in, y, c, ctx);
        return y;
    });
}
