#include "parallax/rl/rollout_buffer.hpp"

#include <doctest/doctest.h>

using namespace parallax;

TEST_CASE("RolloutBuffer: sized at run time")
{
    rl::RolloutBuffer<3, 2> buf(5, 4);
    CHECK(buf.size() == 20);
    CHECK(buf.observations.size() == 60);
    CHECK(buf.actions.size() == 40);
    buf.resize(2, 1);
    CHECK(buf.size() == 2);
    CHECK_THROWS_AS(buf.resize(0, 1), parallax::Error);
}

TEST_CASE("RolloutBuffer: GAE matches a hand computation, episodes cut at done, environments independent")
{
    // Env 0: rewards 1, 2, 3; values 0.5, 1, 1.5; done after step 1; V(last) = 2; gamma 0.9, lambda 0.8.
    //   t = 2: delta = 3 + 0.9 * 2 - 1.5 = 3.3;  A = 3.3;               R = 4.8
    //   t = 1: done, delta = 2 - 1 = 1;         A = 1;                 R = 2
    //   t = 0: delta = 1 + 0.9 * 1 - 0.5 = 1.4; A = 1.4 + 0.72 * 1 = 2.12; R = 2.62
    // Env 1: rewards 0, 0, 1; values 0 everywhere; no done; V(last) = 1.
    //   t = 2: delta = 1 + 0.9 = 1.9; A = 1.9
    //   t = 1: delta = 0;             A = 0.72 * 1.9 = 1.368
    //   t = 0: delta = 0;             A = 0.72 * 1.368 = 0.98496
    rl::RolloutBuffer<1, 1> buf(3, 2);
    const float r[6] = {1, 0, 2, 0, 3, 1}, v[6] = {0.5f, 0, 1, 0, 1.5f, 0};
    for (int i = 0; i < 6; ++i) {
        buf.rewards[std::size_t(i)] = r[i];
        buf.values[std::size_t(i)] = v[i];
    }
    buf.done[2] = 1;  // step 1, env 0
    const float last[2] = {2.f, 1.f};
    buf.compute_gae(last, 0.9, 0.8);
    CHECK(buf.advantages[4] == doctest::Approx(3.3));
    CHECK(buf.returns[4] == doctest::Approx(4.8));
    CHECK(buf.advantages[2] == doctest::Approx(1.0));
    CHECK(buf.returns[2] == doctest::Approx(2.0));
    CHECK(buf.advantages[0] == doctest::Approx(2.12));
    CHECK(buf.returns[0] == doctest::Approx(2.62));
    CHECK(buf.advantages[5] == doctest::Approx(1.9));
    CHECK(buf.advantages[3] == doctest::Approx(1.368));
    CHECK(buf.advantages[1] == doctest::Approx(0.98496));
}

TEST_CASE("RolloutBuffer: gather copies the chosen transitions in the given order")
{
    rl::RolloutBuffer<2, 1> buf(2, 2);  // 4 transitions
    for (std::size_t i = 0; i < 4; ++i) {
        buf.observations[2 * i] = float(10 * i), buf.observations[2 * i + 1] = float(10 * i + 1);
        buf.actions[i] = float(100 + i);
        buf.log_probs[i] = -float(i);
        buf.returns[i] = float(i) / 2;
        buf.advantages[i] = float(i) * 3;
    }
    const std::size_t idx[] = {3, 0};
    float obs[4], act[2], logp[2], ret[2];
    double adv[2];
    buf.gather(idx, 2, obs, act, logp, ret, adv);
    CHECK(obs[0] == 30.f);
    CHECK(obs[1] == 31.f);
    CHECK(obs[2] == 0.f);
    CHECK(obs[3] == 1.f);
    CHECK(act[0] == 103.f);
    CHECK(act[1] == 100.f);
    CHECK(logp[0] == -3.f);
    CHECK(logp[1] == 0.f);
    CHECK(ret[0] == 1.5f);
    CHECK(ret[1] == 0.f);
    CHECK(adv[0] == 9.0);
    CHECK(adv[1] == 0.0);
}
