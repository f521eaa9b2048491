#include "parallax/rl/actor_critic.hpp"

#include "parallax/optim/param_list.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

using namespace parallax;

TEST_CASE("ActorCritic: SB3's names, sizes and initialisation")
{
    rl::ActorCritic<3, 2> ac;
    Rng rng(4);
    ac.init(rng, -0.5);
    optim::ParamList<float> params(ac);
    std::vector<std::string> names;
    for (const auto& p : params) names.push_back(p.name);
    const std::vector<std::string> want = {"pi.0.weight", "pi.0.bias", "pi.2.weight", "pi.2.bias", "pi.4.weight", "pi.4.bias",
                                           "log_std",     "vf.0.weight", "vf.0.bias", "vf.2.weight", "vf.2.bias", "vf.4.weight",
                                           "vf.4.bias"};
    CHECK(names == want);
    CHECK(params.numel() == (3 * 64 + 64 + 64 * 64 + 64 + 64 * 2 + 2) + 2 + (3 * 64 + 64 + 64 * 64 + 64 + 64 + 1));
    CHECK(ac.log_std.value[0] == -0.5f);
    // Orthogonal rows of the heads: the policy head's rows have norm 0.01, the value head's 1.
    auto row_norm = [](const float* w, std::size_t cols) {
        double s = 0;
        for (std::size_t j = 0; j < cols; ++j) s += double(w[j]) * w[j];
        return std::sqrt(s);
    };
    CHECK(row_norm(ac.pi.get<4>().weight.value.data(), 64) == doctest::Approx(0.01).epsilon(1e-4));
    CHECK(row_norm(ac.vf.get<4>().weight.value.data(), 64) == doctest::Approx(1.0).epsilon(1e-4));
    for (std::size_t i = 0; i < 64; ++i) CHECK(ac.pi.get<0>().bias.value[i] == 0.f);
}

TEST_CASE("ActorCritic: log-prob and entropy of the diagonal Gaussian, by hand")
{
    // 1-D: a = 0.3, mean = 0.1, sigma = 0.5: z = 0.4, log p = -0.08 - log 0.5 - log sqrt(2 pi).
    const float a[2] = {0.3f, -1.f}, mean[2] = {0.1f, -1.f};
    const float log_std[2] = {float(std::log(0.5)), 0.f};
    const double half_log_2pi = 0.5 * std::log(2 * M_PI);
    const double want = (-0.08 - std::log(0.5) - half_log_2pi) + (0.0 - 0.0 - half_log_2pi);
    CHECK(rl::ActorCritic<1, 2>::log_prob(a, mean, log_std) == doctest::Approx(want).epsilon(1e-6));
    rl::ActorCritic<1, 2> ac;
    ac.log_std.value[0] = log_std[0];
    ac.log_std.value[1] = log_std[1];
    CHECK(ac.entropy() == doctest::Approx((0.5 + half_log_2pi + std::log(0.5)) + (0.5 + half_log_2pi)).epsilon(1e-6));
}
