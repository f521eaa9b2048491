#include "parallax/rl/ppo_loss.hpp"

#include "parallax/core/random.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <vector>

using namespace parallax;

namespace {
constexpr std::size_t act = 2, m = 6;

struct Case {
    std::vector<float> actions, old_logp, returns;
    std::vector<double> adv, mean, value;
    std::vector<double> log_std;
    rl::PpoLossCoefficients c{0.2, 0.5, 0.01};

    double loss(std::vector<double>* dmean = nullptr, std::vector<double>* dvalue = nullptr, std::vector<double>* dls = nullptr) const
    {
        std::vector<double> dm(m * act), dv(m), dl(act);
        const rl::PpoMinibatch mb{m, actions.data(), old_logp.data(), adv.data(), returns.data()};
        const auto t = rl::ppo_loss<act>(mb, mean.data(), log_std.data(), value.data(), c, dm.data(), dv.data(), dl.data());
        if (dmean) *dmean = dm;
        if (dvalue) *dvalue = dv;
        if (dls) *dls = dl;
        return t.total;
    }
};

Case make_case()
{
    Rng rng(21);
    Case k;
    k.log_std = {-0.3, 0.2};
    for (std::size_t j = 0; j < m; ++j) {
        for (std::size_t i = 0; i < act; ++i) {
            k.mean.push_back(rng.normal() * 0.5);
            k.actions.push_back(float(k.mean.back() + std::exp(k.log_std[i]) * rng.normal()));
        }
        // old log-probs near the current ones: ratios spread over both sides of the clip range.
        const double logp = rl::gaussian_log_prob<act>(k.actions.data() + j * act, k.mean.data() + j * act, k.log_std.data());
        const double shifts[6] = {0.0, 0.5, -0.5, 0.1, -0.1, 0.35};
        k.old_logp.push_back(float(logp + shifts[j]));
        k.adv.push_back(j % 2 ? 1.3 : -0.7);
        k.value.push_back(rng.normal());
        k.returns.push_back(rng.normal());
    }
    return k;
}
}  // namespace

TEST_CASE("ppo_loss: the terms, by hand for one sample")
{
    // One 1-D sample: a = mean, log_std 0, so log p = -log sqrt(2 pi); old log p = log p - log 1.5: ratio 1.5.
    const float a[1] = {0.2f}, old[1] = {float(-0.5 * std::log(2 * M_PI) - std::log(1.5))}, ret[1] = {1.f};
    const double adv[1] = {2.0}, mean[1] = {0.2f}, ls[1] = {0.0}, v[1] = {0.5};
    double dm[1], dv[1], dl[1];
    const rl::PpoMinibatch mb{1, a, old, adv, ret};
    const auto t = rl::ppo_loss<1>(mb, mean, ls, v, {0.2, 0.5, 0.0}, dm, dv, dl);
    // min(1.5 * 2, 1.2 * 2) = 2.4: the clipped term, so no policy gradient.
    CHECK(t.policy_loss == doctest::Approx(-2.4).epsilon(1e-6));
    CHECK(t.value_loss == doctest::Approx(0.25));
    CHECK(t.clip_fraction == 1.0);
    CHECK(t.approx_kl == doctest::Approx(0.5 - std::log(1.5)).epsilon(1e-6));
    CHECK(t.total == doctest::Approx(-2.4 + 0.125).epsilon(1e-6));
    CHECK(dm[0] == 0.0);
    CHECK(dl[0] == 0.0);
    CHECK(dv[0] == doctest::Approx(0.5 * 2 * (0.5 - 1.0)));
}

TEST_CASE("ppo_loss: gradient matches central finite differences")
{
    Case k = make_case();
    std::vector<double> dmean, dvalue, dls;
    k.loss(&dmean, &dvalue, &dls);
    const double h = 1e-6;
    auto fd = [&](double& x) {
        const double keep = x;
        x = keep + h;
        const double up = k.loss();
        x = keep - h;
        const double down = k.loss();
        x = keep;
        return (up - down) / (2 * h);
    };
    for (std::size_t i = 0; i < m * act; ++i) CHECK(dmean[i] == doctest::Approx(fd(k.mean[i])).epsilon(1e-5));
    for (std::size_t j = 0; j < m; ++j) CHECK(dvalue[j] == doctest::Approx(fd(k.value[j])).epsilon(1e-5));
    for (std::size_t i = 0; i < act; ++i) CHECK(dls[i] == doctest::Approx(fd(k.log_std[i])).epsilon(1e-5));
}

TEST_CASE("normalize_advantages: zero mean, unit unbiased std; one sample untouched")
{
    std::vector<double> a = {1, 2, 3, 6};
    rl::normalize_advantages(a);
    double mean = 0, var = 0;
    for (double x : a) mean += x / 4;
    for (double x : a) var += (x - mean) * (x - mean) / 3;
    CHECK(mean == doctest::Approx(0.0).scale(1));
    CHECK(var == doctest::Approx(1.0).epsilon(1e-6));
    std::vector<double> one = {5};
    rl::normalize_advantages(one);
    CHECK(one[0] == 5);
}
