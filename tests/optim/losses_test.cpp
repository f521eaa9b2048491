#include "parallax/optim/losses.hpp"

#include "parallax/core/random.hpp"

#include "golden.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax;
using namespace parallax::optim;

using Img = Shape<3, 2, 5>;  // the script's (2, 3, 2, 5): batch 2

namespace {
template <class T>
Tensor<Img, T> tensor_from(const nlohmann::json& v)
{
    Tensor<Img, T> t(2);
    REQUIRE(v.size() == t.size());
    for (std::size_t i = 0; i < t.size(); ++i) t[i] = T(v[i].get<double>());
    return t;
}
template <class T>
double run(const std::string& name, const Tensor<Img, T>& p, const Tensor<Img, T>& t, Tensor<Img, T>& d)
{
    if (name == "l1") return l1_loss(p, t, d);
    if (name == "mse") return mse_loss(p, t, d);
    if (name == "smooth_l1_beta1") return smooth_l1_loss(p, t, d, 1.0);
    if (name == "smooth_l1_beta0.5") return smooth_l1_loss(p, t, d, 0.5);
    REQUIRE(name == "smooth_l1_beta0");
    return smooth_l1_loss(p, t, d, 0.0);
}
}  // namespace

TEST_CASE_TEMPLATE("losses: value and gradient match torch.nn.functional (mean reduction)", T, float, double)
{
    const auto& g = optim_test::golden().at("losses");
    const auto target = tensor_from<T>(g.at("target"));
    std::size_t checked = 0;
    for (const auto& c : g.at("cases")) {
        const auto pred = tensor_from<T>(c.at("pred"));
        for (const auto& item : c.at("losses").items()) {
            const std::string name = item.key();
            const nlohmann::json& want = item.value();
            INFO(c.at("pred_name").get<std::string>() << " " << name);
            Tensor<Img, T> d;
            const double value = run(name, pred, target, d);
            CHECK(d.batch() == 2);
            CHECK(std::abs(value - want.at("value").get<double>()) <= optim_test::rel_tol<T> * want.at("value").get<double>());
            optim_test::check_close<T>(std::span<const T>(d.data(), d.size()), want.at("grad"), name);
            CHECK(value == run(name, pred, target, d));  // the value-only overloads agree
            ++checked;
        }
    }
    CHECK(checked == 10);
}

TEST_CASE("losses: Smooth L1 (beta 1) is 0.5 * MSE on [0, 1] images (SPEC §2)")
{
    Rng rng(4);
    Tensor<Shape<8, 8, 3>> pred(4), target(4), ds, dm;
    fill_uniform(pred, rng, 0.f, 1.f);
    fill_uniform(target, rng, 0.f, 1.f);
    const double s = smooth_l1_loss(pred, target, ds, 1.0), m = mse_loss(pred, target, dm);
    CHECK(s == doctest::Approx(0.5 * m).epsilon(1e-12));
    for (std::size_t i = 0; i < ds.size(); ++i) CHECK(ds[i] == doctest::Approx(0.5f * dm[i]).epsilon(1e-6));
}

TEST_CASE("losses: hand cases, LossConfig, bad input")
{
    Tensor<Shape<2>, double> p(1), t(1), d;
    p[0] = 3.0;  p[1] = 0.5;
    t[0] = 0.0;  t[1] = 0.0;
    CHECK(l1_loss(p, t, d) == doctest::Approx(1.75));
    CHECK(d[0] == 0.5);
    CHECK(mse_loss(p, t) == doctest::Approx((9.0 + 0.25) / 2));
    // d = 3: |d| - 0.5; d = 0.5: 0.5 d^2
    CHECK(smooth_l1_loss(p, t, d, 1.0) == doctest::Approx((2.5 + 0.125) / 2));
    CHECK(d[0] == doctest::Approx(0.5));
    CHECK(d[1] == doctest::Approx(0.25));
    LossConfig cfg;  // smooth_l1, beta 1 (SPEC Decision 3)
    CHECK(cfg(p, t) == doctest::Approx((2.5 + 0.125) / 2));
    cfg.kind = "l2";
    CHECK(cfg(p, t, d) == doctest::Approx((9.0 + 0.25) / 2));
    CHECK(d[0] == doctest::Approx(3.0));
    cfg.kind = "huber";
    CHECK_THROWS_AS(cfg(p, t), parallax::Error);
    Tensor<Shape<2>, double> other(2);
    CHECK_THROWS_AS(l1_loss(p, other), parallax::Error);
    CHECK_THROWS_AS(smooth_l1_loss(p, t, nullptr, -1.0), parallax::Error);
}
