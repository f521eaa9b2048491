#include "parallax/layers/tanh.hpp"

#include "activation_checks.hpp"

#include <cmath>

using namespace parallax;

namespace {
double naive(double v)
{
    return (std::exp(v) - std::exp(-v)) / (std::exp(v) + std::exp(-v));
}
}  // namespace

TEST_CASE("Tanh: shapes") { activation_checks::shapes<Tanh>(); }

TEST_CASE_TEMPLATE("Tanh: forward matches a naive loop", T, float, double) { activation_checks::forward<Tanh, T>(naive); }

TEST_CASE("Tanh: gradients match finite differences") { activation_checks::gradients<Tanh>(); }

TEST_CASE("Tanh: a thread pool gives the same bits as no pool") { activation_checks::pool_bits<Tanh>(); }

TEST_CASE("Tanh: save/load round trip (nothing to store)") { activation_checks::round_trip<Tanh>(); }
