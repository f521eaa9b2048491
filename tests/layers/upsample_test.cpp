#include "parallax/layers/upsample.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "parallax/io/serialize.hpp"

#include <doctest/doctest.h>

#include <sstream>

using namespace parallax;

using Up = Upsample2xLayer<Shape<3, 4, 5>, double>;

TEST_CASE("Upsample2x: shapes")
{
    static_assert(Layer<Up>);
    static_assert(LayerConfig<Upsample2x, Shape<8, 8, 896>>);
    static_assert(std::is_same_v<Up::out_shape, Shape<6, 8, 5>>);
    static_assert(std::is_same_v<Upsample2x::bind<Shape<1, 1, 1>>::out_shape, Shape<2, 2, 1>>);
    Up u;
    CHECK(parameter_count(u) == 0);
}

TEST_CASE("Upsample2x: forward matches a naive loop (nearest: source index = floor(out / 2))")
{
    Rng rng(1);
    Tensor<Shape<3, 4, 5>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    Tensor<Shape<6, 8, 5>, double> y;
    Up u;
    Up::Cache c;
    ThreadPool pool(2);
    for (ThreadPool* p : {static_cast<ThreadPool*>(nullptr), &pool}) {
        Context ctx;
        ctx.pool = p;
        u.forward(x, y, c, ctx);
        REQUIRE(y.batch() == 2);
        for (std::size_t b = 0; b < 2; ++b)
            for (std::size_t h = 0; h < 6; ++h)
                for (std::size_t w = 0; w < 8; ++w)
                    for (std::size_t ch = 0; ch < 5; ++ch) CHECK(y(b, h, w, ch) == x(b, h / 2, w / 2, ch));
    }
    // Hand case: one 1x2 image.
    Upsample2xLayer<Shape<1, 2, 1>, double> tiny;
    Tensor<Shape<1, 2, 1>, double> t(1);
    t[0] = 1;
    t[1] = 2;
    Tensor<Shape<2, 4, 1>, double> ty;
    decltype(tiny)::Cache tc;
    Context ctx;
    tiny.forward(t, ty, tc, ctx);
    const double want[8] = {1, 1, 2, 2, 1, 1, 2, 2};
    for (std::size_t i = 0; i < 8; ++i) CHECK(ty[i] == want[i]);
}

TEST_CASE("Upsample2x: gradients match finite differences")
{
    Rng rng(2);
    Tensor<Shape<3, 4, 5>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    Up u;
    Context ctx;
    const auto rep = grad_check(u, x, ctx, 1e-6, 400);
    INFO(rep.worst);
    CHECK(rep.checked == x.size());
    CHECK(rep.max_error < 1e-8);
}

TEST_CASE("Upsample2x: save/load round trip")
{
    Up a, b;
    std::stringstream s;
    io::save_state(a, s);
    CHECK(io::collect_state(a).empty());
    io::load_state(b, s, "memory");
    CHECK(s.peek() == std::char_traits<char>::eof());
}
