#include "parallax/layers/patch_expand.hpp"

#include "parallax/autodiff/grad_check.hpp"
#include "round_trip.hpp"

#include <cmath>

using namespace parallax;
using Expand = PatchExpandLayer<Shape<2, 3, 4>, 2, 2, double>;   // PatchExpand on C = 4
using Final = PatchExpandLayer<Shape<2, 2, 3>, 3, 3, double>;    // FinalExpand<3> on C = 3

TEST_CASE("PatchExpand: shapes")
{
    static_assert(Layer<Expand> && Layer<Final>);
    static_assert(std::is_same_v<PatchExpand::bind<Shape<4, 4, 768>>::out_shape, Shape<8, 8, 384>>);
    static_assert(std::is_same_v<FinalExpand<2>::bind<Shape<32, 32, 96>>::out_shape, Shape<64, 64, 96>>);
    static_assert(std::is_same_v<FinalExpand<4>::bind<Shape<64, 128, 96>>::out_shape, Shape<256, 512, 96>>);
    Expand e;
    CHECK(parameter_count(e) == 8 * 4 + 2 * 2);   // Linear(C -> 2C, no bias) + LayerNorm(C/2)
}

// einops 'b h w (p1 p2 c) -> b (h p1) (w p2) c', then LayerNorm over c.
template <class L>
void check_forward()
{
    constexpr std::size_t H = L::height, W = L::width, C = L::channels, S = L::scale, O = L::out_channels;
    Rng rng(1);
    L e;
    e.init(rng);
    fill_normal(e.expand.weight.value, rng, 0.0, 1.0);
    fill_normal(e.norm.weight.value, rng, 1.0, 0.5);
    Tensor<typename L::in_shape, double> x(2);
    Tensor<typename L::out_shape, double> y;
    fill_normal(x, rng, 0.0, 1.0);
    typename L::Cache c;
    Context ctx;
    e.forward(x, y, c, ctx);
    for (std::size_t b = 0; b < 2; ++b)
        for (std::size_t h = 0; h < H; ++h)
            for (std::size_t w = 0; w < W; ++w)
                for (std::size_t p1 = 0; p1 < S; ++p1)
                    for (std::size_t p2 = 0; p2 < S; ++p2) {
                        double v[O], mean = 0, var = 0;
                        for (std::size_t ch = 0; ch < O; ++ch) {
                            const std::size_t k = p1 * S * O + p2 * O + ch;
                            double acc = 0;
                            for (std::size_t i = 0; i < C; ++i) acc += e.expand.weight.value(0, k, i) * x(b, h, w, i);
                            v[ch] = acc;
                            mean += acc / O;
                        }
                        for (double t : v) var += (t - mean) * (t - mean) / O;
                        for (std::size_t ch = 0; ch < O; ++ch)
                            CHECK(y(b, h * S + p1, w * S + p2, ch) ==
                                  doctest::Approx((v[ch] - mean) / std::sqrt(var + 1e-5) * e.norm.weight.value[ch]).epsilon(1e-10));
                    }
}

TEST_CASE("PatchExpand: forward matches the einops rearrangement")
{
    check_forward<Expand>();
    check_forward<Final>();
}

TEST_CASE("PatchExpand: gradients match finite differences")
{
    Rng rng(2);
    Expand e;
    e.init(rng);
    fill_normal(e.expand.weight.value, rng, 0.0, 1.0);
    Tensor<Shape<2, 3, 4>, double> x(2);
    fill_normal(x, rng, 0.0, 1.0);
    Context ctx;
    const auto rep = grad_check(e, x, ctx);
    INFO(rep.worst);
    CHECK(rep.max_error < 1e-6);
    Final f;
    f.init(rng);
    Tensor<Shape<2, 2, 3>, double> x2(2);
    fill_normal(x2, rng, 0.0, 1.0);
    const auto rep2 = grad_check(f, x2, ctx);
    INFO(rep2.worst);
    CHECK(rep2.max_error < 1e-6);
}

TEST_CASE("PatchExpand: save/load round trip")
{
    Rng rng(3);
    Expand e;
    e.init(rng);
    Tensor<Shape<2, 3, 4>, double> x(1);
    fill_normal(x, rng, 0.0, 1.0);
    check_round_trip(e, x, [](Expand& l, const auto& in) {
        Tensor<Expand::out_shape, double> y;
        Expand::Cache c;
        Context ctx;
        l.forward(in, y, c, ctx);
        return y;
    });
}
