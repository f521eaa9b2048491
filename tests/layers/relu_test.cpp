#include "parallax/layers/relu.hpp"

#include "activation_checks.hpp"

#include <cmath>

using namespace parallax;

namespace {
double naive(double v)
{
    return v > 0 ? v : 0.0;
}
}  // namespace

TEST_CASE("ReLU: shapes") { activation_checks::shapes<ReLU>(); }

TEST_CASE_TEMPLATE("ReLU: forward matches a naive loop", T, float, double) { activation_checks::forward<ReLU, T>(naive); }

TEST_CASE("ReLU: gradients match finite differences") { activation_checks::gradients<ReLU>(); }

TEST_CASE("ReLU: a thread pool gives the same bits as no pool") { activation_checks::pool_bits<ReLU>(); }

TEST_CASE("ReLU: save/load round trip (nothing to store)") { activation_checks::round_trip<ReLU>(); }

TEST_CASE("ReLU: backward passes dy where x > 0 and 0 elsewhere (0 at x == 0, as PyTorch)")
{
    ReLULayer<Shape<4>, double> l;
    Tensor<Shape<4>, double> x(1), y, dy(1), dx;
    const double xs[] = {-1.0, 0.0, 2.0, -0.5};
    for (std::size_t i = 0; i < 4; ++i) {
        x[i] = xs[i];
        dy[i] = double(i + 1);
    }
    ReLULayer<Shape<4>, double>::Cache c;
    Context ctx;
    l.forward(x, y, c, ctx);
    l.backward(x, y, dy, dx, c, ctx);
    CHECK(dx[0] == 0.0);
    CHECK(dx[1] == 0.0);
    CHECK(dx[2] == 3.0);
    CHECK(dx[3] == 0.0);
}
