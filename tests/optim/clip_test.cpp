#include "parallax/optim/clip.hpp"

#include "parallax/core/random.hpp"
#include "parallax/layers/linear.hpp"

#include "golden.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax;
using namespace parallax::optim;
using optim_test::MockNet;

TEST_CASE_TEMPLATE("clip_grad_norm: matches torch.nn.utils.clip_grad_norm_", T, float, double)
{
    const auto& cases = optim_test::golden().at("clip").at(sizeof(T) == 4 ? "f32" : "f64");
    REQUIRE(cases.size() == 2);
    for (const auto& c : cases) {
        MockNet<T> net;
        ParamList<T> params(net);
        optim_test::load_into(params, optim_test::golden().at("grads")[0], true);
        const double total = clip_grad_norm(params, c.at("max_norm").get<double>());
        INFO("max_norm " << c.at("max_norm").get<double>());
        CHECK(std::abs(total - c.at("total").get<double>()) <= optim_test::rel_tol<T> * c.at("total").get<double>());
        for (const auto& p : params)
            optim_test::check_close<T>(std::span<const T>(p.grad, p.size), c.at("grads_after").at(p.name), p.name);
    }
}

TEST_CASE("clip_grad_norm: hand case, net overload, no change below the limit")
{
    MockNet<double> net;
    net.b0.grad[0] = 3.0;
    net.w0.grad[5] = 4.0;  // total norm 5
    CHECK(grad_norm(ParamList<double>(net)) == doctest::Approx(5.0).epsilon(1e-15));
    CHECK(clip_grad_norm(net, 10.0) == doctest::Approx(5.0).epsilon(1e-15));
    CHECK(net.b0.grad[0] == 3.0);
    CHECK(clip_grad_norm(net, 1.0) == doctest::Approx(5.0).epsilon(1e-15));
    CHECK(net.b0.grad[0] == doctest::Approx(3.0 / (5.0 + 1e-6)).epsilon(1e-15));
    CHECK(net.w0.grad[5] == doctest::Approx(4.0 / (5.0 + 1e-6)).epsilon(1e-15));
    CHECK_THROWS_AS(clip_grad_norm(net, -1.0), parallax::Error);

    // A mild clip (factor 0.8), and torch's edge: max_norm == total still scales by total / (total + 1e-6).
    MockNet<double> m;
    m.b0.grad[0] = 3.0;
    m.w0.grad[5] = 4.0;
    clip_grad_norm(m, 4.0);
    CHECK(m.b0.grad[0] == doctest::Approx(3.0 * 4.0 / (5.0 + 1e-6)).epsilon(1e-15));
    const double total = grad_norm(ParamList<double>(m));
    const double before = m.w0.grad[5];
    clip_grad_norm(m, total);
    CHECK(m.w0.grad[5] == doctest::Approx(before * total / (total + 1e-6)).epsilon(1e-15));
    CHECK(m.w0.grad[5] < before);
}

TEST_CASE("clip_grad_norm: the norm does not depend on the thread count")
{
    LinearLayer<Shape<256>, 300, true, float> net;  // > 1 block per thread
    Rng rng(2);
    net.visit_parameters([&](std::string_view, auto& p) { fill_normal(p.grad, rng, 0.f, 1.f); });
    ParamList<float> params(net);
    ThreadPool pool(3);
    const double one = grad_norm(params), three = grad_norm(params, &pool);
    CHECK(one == three);
    double naive = 0;
    for (const auto& p : params)
        for (std::size_t i = 0; i < p.size; ++i) naive += double(p.grad[i]) * double(p.grad[i]);
    CHECK(one == doctest::Approx(std::sqrt(naive)).epsilon(1e-12));
}
