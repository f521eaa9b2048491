#include "parallax/layers/sigmoid.hpp"

#include "activation_checks.hpp"

#include <cmath>

using namespace parallax;

namespace {
double naive(double v)
{
    return 1.0 / (1.0 + std::exp(-v));
}
}  // namespace

TEST_CASE("Sigmoid: shapes") { activation_checks::shapes<Sigmoid>(); }

TEST_CASE_TEMPLATE("Sigmoid: forward matches a naive loop", T, float, double) { activation_checks::forward<Sigmoid, T>(naive); }

TEST_CASE("Sigmoid: gradients match finite differences") { activation_checks::gradients<Sigmoid>(); }

TEST_CASE("Sigmoid: a thread pool gives the same bits as no pool") { activation_checks::pool_bits<Sigmoid>(); }

TEST_CASE("Sigmoid: save/load round trip (nothing to store)") { activation_checks::round_trip<Sigmoid>(); }
