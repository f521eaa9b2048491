#include "parallax/layers/concat.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"
#include "parallax/layers/concepts.hpp"

#include <doctest/doctest.h>

#include <sstream>

using namespace parallax;

using A = Shape<3, 4, 2>;
using B = Shape<3, 4, 5>;
using Cat = ConcatLayer<A, B, double>;

// A binary op is not a Layer; these wrappers hold one input fixed so grad_check can probe the other.
template <bool ProbeA>
struct CatWith {
    using in_shape = std::conditional_t<ProbeA, A, B>;
    using out_shape = Cat::out_shape;
    using value_type = double;
    struct Cache {};
    Cat cat;
    Tensor<std::conditional_t<ProbeA, B, A>, double> fixed;

    void forward(const Tensor<in_shape, double>& x, Tensor<out_shape, double>& y, Cache&, Context& ctx) const
    {
        if constexpr (ProbeA) cat.forward(x, fixed, y, ctx);
        else cat.forward(fixed, x, y, ctx);
    }
    void backward(const Tensor<in_shape, double>&, const Tensor<out_shape, double>&, const Tensor<out_shape, double>& dy,
                  Tensor<in_shape, double>& dx, Cache&, Context& ctx)
    {
        Tensor<std::conditional_t<ProbeA, B, A>, double> other;
        if constexpr (ProbeA) cat.backward(dy, dx, other, ctx);
        else cat.backward(dy, other, dx, ctx);
    }
    template <class F>
    void visit_parameters(F&&) {}
};

TEST_CASE("Concat: shapes")
{
    static_assert(std::is_same_v<Cat::out_shape, Shape<3, 4, 7>>);
    static_assert(std::is_same_v<ConcatLayer<Shape<64, 96>, Shape<64, 96>>::out_shape, Shape<64, 192>>);  // Swin tokens
    static_assert(std::is_same_v<ConcatLayer<Shape<8, 8, 448>, Shape<8, 8, 448>>::out_shape, Shape<8, 8, 896>>);
    static_assert(Layer<CatWith<true>> && Layer<CatWith<false>>);
}

TEST_CASE("Concat: forward matches a naive loop, order [a, b]; backward splits")
{
    Rng rng(1);
    Tensor<A, double> a(2), da;
    Tensor<B, double> b(2), db;
    fill_normal(a, rng, 0.0, 1.0);
    fill_normal(b, rng, 0.0, 1.0);
    Tensor<Shape<3, 4, 7>, double> y;
    Cat cat;
    ThreadPool pool(2);
    for (ThreadPool* p : {static_cast<ThreadPool*>(nullptr), &pool}) {
        cat.forward(a, b, y, p);
        REQUIRE(y.batch() == 2);
        for (std::size_t n = 0; n < 2; ++n)
            for (std::size_t h = 0; h < 3; ++h)
                for (std::size_t w = 0; w < 4; ++w)
                    for (std::size_t c = 0; c < 7; ++c)
                        CHECK(y(n, h, w, c) == (c < 2 ? a(n, h, w, c) : b(n, h, w, c - 2)));
        cat.backward(y, da, db, p);  // dy = y: the split must give back a and b
        for (std::size_t i = 0; i < a.size(); ++i) CHECK(da[i] == a[i]);
        for (std::size_t i = 0; i < b.size(); ++i) CHECK(db[i] == b[i]);
    }
    Tensor<B, double> short_b(1);
    CHECK_THROWS_AS(cat.forward(a, short_b, y), Error);
}

TEST_CASE("Concat: gradients match finite differences for both inputs")
{
    Rng rng(2);
    Context ctx;
    {
        CatWith<true> l;
        l.fixed.resize(2);
        fill_normal(l.fixed, rng, 0.0, 1.0);
        Tensor<A, double> x(2);
        fill_normal(x, rng, 0.0, 1.0);
        const auto rep = grad_check(l, x, ctx, 1e-6, 400);
        INFO(rep.worst);
        CHECK(rep.max_error < 1e-8);
    }
    {
        CatWith<false> l;
        l.fixed.resize(2);
        fill_normal(l.fixed, rng, 0.0, 1.0);
        Tensor<B, double> x(2);
        fill_normal(x, rng, 0.0, 1.0);
        const auto rep = grad_check(l, x, ctx, 1e-6, 400);
        INFO(rep.worst);
        CHECK(rep.max_error < 1e-8);
    }
}

TEST_CASE("Concat: save/load round trip")
{
    // No state: a wrapped concat saves and loads nothing.
    CatWith<true> a, b;
    std::stringstream s;
    io::save_state(a, s);
    CHECK(io::collect_state(a).empty());
    io::load_state(b, s, "memory");
    CHECK(s.peek() == std::char_traits<char>::eof());
}
