// A program that uses parallax the way a user does: one forward pass of a small Sequential net
// (Linear, a ReLU where the library has one, Linear), printing the sum of its outputs. Every
// consumer project under tests/consumers/ builds this same file, so all must print the same number.
#include <parallax/layers/linear.hpp>
#include <parallax/nets/sequential.hpp>
#if __has_include(<parallax/layers/relu.hpp>)
#include <parallax/layers/relu.hpp>
using Net = parallax::Sequential<parallax::Shape<4>, parallax::Linear<8>, parallax::ReLU, parallax::Linear<2>>;
#else
using Net = parallax::Sequential<parallax::Shape<4>, parallax::Linear<8>, parallax::Linear<2>>;
#endif

#include <cmath>
#include <cstdio>

int main()
{
    parallax::Rng rng(1);
    Net net;
    net.init(rng);
    parallax::Tensor<parallax::Shape<4>> x(3);
    parallax::fill_normal(x, rng, 0.f, 1.f);
    parallax::Tensor<Net::out_shape> y;
    Net::Cache cache;
    parallax::Context ctx;
    net.forward(x, y, cache, ctx);
    double sum = 0;
    for (float v : y) sum += v;
    std::printf("%.6f\n", sum);
    return std::isfinite(sum) ? 0 : 1;
}
