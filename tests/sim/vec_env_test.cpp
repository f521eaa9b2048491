#include "parallax/sim/vec_env.hpp"

#include "parallax/sim/nav_env.hpp"

#include <doctest/doctest.h>

#include <vector>

using namespace parallax;
using namespace parallax::sim;

namespace {
using Envs = VecEnv<IndoorNavEnv>;

// Actions that depend on (env, step) only, so any schedule sees the same ones.
std::vector<IndoorNavEnv::Action> actions_at(std::size_t n, int t)
{
    std::vector<IndoorNavEnv::Action> a(n);
    for (std::size_t i = 0; i < n; ++i) {
        Rng r = Rng(1234).split(i).split(std::uint64_t(t));
        a[i] = {r.uniform(0.5f, 3.f), r.uniform(-2.f, 2.f), r.uniform(-0.5f, 0.5f), r.uniform(-1.f, 1.f)};
    }
    return a;
}

struct Trace {
    std::vector<float> rewards, images, nav;
    std::vector<int> dones;
};

Trace run(std::size_t threads, std::size_t n, int steps)
{
    NavEnvParams p;
    p.time_limit = 1.5;  // 15 steps: several auto-resets in the run
    ThreadPool pool(threads);
    Envs envs(n, p, &pool);
    envs.reset(77);
    Trace t;
    for (int s = 0; s < steps; ++s) {
        const auto a = actions_at(n, s);
        envs.step(a);
        for (std::size_t i = 0; i < n; ++i) {
            t.rewards.push_back(envs.transition(i).reward);
            t.dones.push_back(envs.done(i));
        }
    }
    t.images.assign(envs.images().begin(), envs.images().end());
    t.nav.assign(envs.nav().begin(), envs.nav().end());
    return t;
}
}  // namespace

TEST_CASE("VecEnv: results are identical for any thread count")
{
    const Trace one = run(1, 5, 40), three = run(3, 5, 40);
    CHECK(one.rewards == three.rewards);
    CHECK(one.dones == three.dones);
    CHECK(one.images == three.images);
    CHECK(one.nav == three.nav);
    int resets = 0;
    for (int d : one.dones) resets += d;
    CHECK(resets >= 5);
}

TEST_CASE("VecEnv: env i's episode k is a plain NavEnv reset from Rng(seed).split(i).split(k)")
{
    NavEnvParams p;
    p.time_limit = 0.3;
    Envs envs(3, p);
    envs.reset(5);
    IndoorNavEnv solo(p);
    solo.reset(Rng(5).split(2).split(0));
    CHECK(solo.episode().start == envs.env(2).episode().start);
    CHECK(solo.episode().goal == envs.env(2).episode().goal);
    CHECK(std::vector<float>(solo.observation().image.begin(), solo.observation().image.end()) ==
          std::vector<float>(envs.images().sample(2), envs.images().sample(2) + Shape<64, 64, 3>::size));
    // Different envs see different episodes.
    CHECK(envs.env(0).episode().world.obstacles.size() + envs.env(0).episode().start.y() !=
          envs.env(1).episode().world.obstacles.size() + envs.env(1).episode().start.y());

    // After three steps of 0.1 s the episodes are truncated and env 2 starts its episode 1.
    const std::vector<IndoorNavEnv::Action> hover(3, {0.f, 0.f, 0.f, 0.f});
    for (int s = 0; s < 3; ++s) envs.step(hover);
    CHECK(envs.done(2));
    CHECK(envs.transition(2).truncated);
    CHECK(envs.episode(2) == 1);
    IndoorNavEnv next(p);
    next.reset(Rng(5).split(2).split(1));
    CHECK(next.episode().start == envs.env(2).episode().start);
    CHECK(envs.observation(2).nav == next.observation().nav);
    // The terminal observation is kept: it was taken hovering near the old start.
    CHECK(envs.final_observation(2).nav[0] == doctest::Approx(solo.observation().nav[0]).epsilon(1e-3));
    CHECK_THROWS_AS(envs.step(std::vector<IndoorNavEnv::Action>(2)), parallax::Error);
}
