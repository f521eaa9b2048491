#include "parallax/layers/gelu.hpp"

#include "activation_checks.hpp"
#include "golden.hpp"

#include <cmath>

using namespace parallax;

namespace {
double naive(double v)
{
    return 0.5 * v * (1.0 + std::erf(v / std::sqrt(2.0)));
}
}  // namespace

TEST_CASE("GELU: shapes") { activation_checks::shapes<GELU>(); }

TEST_CASE_TEMPLATE("GELU: forward matches a naive loop", T, float, double) { activation_checks::forward<GELU, T>(naive); }

TEST_CASE("GELU: gradients match finite differences") { activation_checks::gradients<GELU>(); }

TEST_CASE("GELU: a thread pool gives the same bits as no pool") { activation_checks::pool_bits<GELU>(); }

TEST_CASE("GELU: save/load round trip (nothing to store)") { activation_checks::round_trip<GELU>(); }

TEST_CASE("GELU: golden values from PyTorch (scripts/make_golden_norms.py)")
{
    const auto g = golden::load(PARALLAX_TEST_DATA_DIR "/golden_gelu.txt");
    const auto& gx = g.at("x");
    const std::size_t n = gx.values.size();
    REQUIRE(n == 37 * 5);
    using L = GELULayer<Shape<5>, float>;
    L l;
    Tensor<Shape<5>, float> x(37), y, dy(37), dx;
    for (std::size_t i = 0; i < n; ++i) {
        x[i] = float(gx.values[i]);
        dy[i] = float(g.at("dy").values[i]);
    }
    L::Cache c;
    Context ctx;
    l.forward(x, y, c, ctx);
    l.backward(x, y, dy, dx, c, ctx);
    golden::check_close(y.data(), g.at("y"), 1e-5);
    golden::check_close(dx.data(), g.at("dx"), 1e-5);
}
