#include "parallax/optim/adam.hpp"

#include "parallax/core/random.hpp"
#include "parallax/optim/concepts.hpp"

#include "golden.hpp"

#include <doctest/doctest.h>

#include <vector>

using namespace parallax;
using namespace parallax::optim;
using optim_test::MockNet;

namespace {
template <class T>
auto make_adam(MockNet<T>& net, const nlohmann::json& c)
{
    const auto& o = c.at("options");
    AdamOptions opts{.lr = o.at("lr"), .beta1 = o.at("beta1"), .beta2 = o.at("beta2"), .eps = o.at("eps"),
                     .weight_decay = o.at("weight_decay")};
    return Adam(net, opts, optim_test::golden_groups(c));
}
}  // namespace

TEST_CASE_TEMPLATE("Adam: matches torch.optim.Adam (coupled decay, a group with its own lr)", T, float, double)
{
    static_assert(Optimizer<Adam<T>>);
    optim_test::check_optimizer_case<T>("adam", make_adam<T>);
}

TEST_CASE("Adam: options default to torch.optim.Adam's")
{
    const AdamOptions o;  // Adam and AdamW share one options template: only weight_decay's default differs
    CHECK(std::vector<double>{o.lr, o.beta1, o.beta2, o.eps, o.weight_decay} == std::vector<double>{1e-3, 0.9, 0.999, 1e-8, 0.0});
}

TEST_CASE("Adam: the first step by hand")
{
    // t = 1: m = (1 - b1) g, v = (1 - b2) g^2, so m / (1 - b1) / (sqrt(v / (1 - b2)) + eps) = g / (|g| + eps).
    MockNet<double> net;
    net.w0.value.fill(2.0);
    net.w0.grad.fill(-3.0);
    Adam opt(net, {.lr = 0.1, .eps = 1e-8});
    opt.step();
    CHECK(net.w0.value[5] == doctest::Approx(2.0 + 0.1 * 3.0 / (3.0 + 1e-8)).epsilon(1e-14));
    CHECK(opt.steps(0) == 1);
}

TEST_CASE_TEMPLATE("Adam: the SIMD kernel matches its scalar reference", T, float, double)
{
    Rng rng(7);
    const std::size_t n = 1000 + 13;  // a tail on every vector width
    Tensor<Shape<1>, T> p(n), g(n), m(n), v(n);
    fill_normal(p, rng, T(0), T(1));
    fill_normal(g, rng, T(0), T(1));
    fill_normal(m, rng, T(0), T(0.1));
    fill_uniform(v, rng, T(0), T(0.1));
    Tensor<Shape<1>, T> p2 = p, m2 = m, v2 = v;
    optim::detail::AdamCoeffs<T> c;
    c.decay = T(0.995);
    c.weight_decay = T(0.01);
    c.bias_correction2_sqrt = T(0.05);
    c.neg_step_size = T(-0.3);
    optim::detail::adam_update(p.data(), g.data(), m.data(), v.data(), n, c);
    optim::detail::adam_update_reference(p2.data(), g.data(), m2.data(), v2.data(), n, c);
    const double tol = sizeof(T) == 4 ? 1e-6 : 1e-14;
    for (std::size_t i = 0; i < n; ++i) {
        INFO(i);
        CHECK(std::abs(double(p[i]) - double(p2[i])) <= tol * (1 + std::abs(double(p2[i]))));
        CHECK(std::abs(double(m[i]) - double(m2[i])) <= tol * (1 + std::abs(double(m2[i]))));
        CHECK(std::abs(double(v[i]) - double(v2[i])) <= tol * (1 + std::abs(double(v2[i]))));
    }
}

TEST_CASE("Adam: rejects bad hyper-parameters")
{
    MockNet<float> net;
    CHECK_THROWS_AS(Adam(net, {.beta1 = 1.0}), parallax::Error);
    CHECK_THROWS_AS(Adam(net, {.eps = -1.0}), parallax::Error);
    CHECK_THROWS_AS(Adam(net, {.lr = -1e-3}), parallax::Error);
    Adam opt(net);
    CHECK_THROWS_AS(opt.set_lr(3, 1e-3), parallax::Error);
}
