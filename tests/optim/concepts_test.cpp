#include "parallax/optim/concepts.hpp"

#include "parallax/optim/adam.hpp"
#include "parallax/optim/adamw.hpp"
#include "parallax/optim/sgd.hpp"

#include <doctest/doctest.h>

using namespace parallax::optim;

namespace {
struct NotAnOptimizer {
    using value_type = float;
    void step() {}
};
// A user optimizer: the concept asks for the interface only.
struct Frozen {
    using value_type = float;
    void step() {}
    void zero_grad() {}
    void set_lr(std::size_t, double) {}
    void set_lr(double) {}
    double lr(std::size_t) const { return 0; }
    std::size_t group_count() const { return 1; }
    template <class F>
    void visit_state(F&&) {}
};
}  // namespace

TEST_CASE("Optimizer: SGD, Adam, AdamW and a user type satisfy it; a partial type does not")
{
    static_assert(Optimizer<SGD<float>>);
    static_assert(Optimizer<Adam<double>>);
    static_assert(Optimizer<AdamW<float>>);
    static_assert(Optimizer<Frozen>);
    static_assert(!Optimizer<NotAnOptimizer>);
    static_assert(!Optimizer<int>);
    CHECK(true);
}
