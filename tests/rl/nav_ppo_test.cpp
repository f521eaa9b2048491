#include "parallax/rl/nav_ppo.hpp"

#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/rl/cnn_feature_encoder.hpp"
#include "parallax/rl/feature_extractor.hpp"
#include "parallax/rl/ground_truth_depth.hpp"
#include "parallax/sim/nav_env.hpp"

#include "../core/thread_group.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <string>
#include <thread>
#include <vector>

using namespace parallax;

using Env = sim::NavEnv<sim::Terrain::indoor, 16>;
using Fx = rl::AuxFeatureExtractor<CnnEncoderDecoder<Shape<16, 16, 3>, 4>, rl::AuxTask::view_synthesis>;
using E2e = rl::CnnFeatureEncoder<Shape<16, 16, 3>, 4>;
using Depth = rl::GroundTruthDepth<Shape<16, 16, 3>, 2>;

namespace {
rl::NavPpoConfig small_config()
{
    rl::NavPpoConfig c;
    c.n_envs = 2;
    c.ppo.n_steps = 12;
    c.ppo.batch_size = 8;
    c.ppo.n_epochs = 2;
    c.aux.every = 4;
    c.aux.batch = 4;
    return c;
}
sim::NavEnvParams short_episodes(double seconds = 2.0)
{
    auto p = sim::NavEnvParams::indoor();
    p.time_limit = seconds;  // 20 steps by default: truncation happens inside the second rollout
    return p;
}

// Everything a checkpoint holds, copied in memory (io/checkpoint.hpp writes the same visitors to a file).
template <class Agent>
struct Snapshot {
    std::map<std::string, std::vector<unsigned char>> tensors, state;
    std::map<std::string, std::vector<std::byte>, std::less<>> blobs;

    explicit Snapshot(Agent& a)
    {
        auto grab = [&](auto& m) {
            return [&m](std::string_view n, auto& x) {
                auto& t = [&]() -> auto& { if constexpr (requires { x.value; }) return x.value; else return x; }();
                auto& v = m[std::string(n)];
                v.resize(t.size() * sizeof(float));
                std::memcpy(v.data(), t.data(), v.size());
            };
        };
        a.visit_parameters(grab(tensors));
        a.visit_buffers(grab(tensors));
        a.visit_state([&](std::string_view n, auto s) {
            auto& v = state[std::string(n)];
            v.resize(s.size_bytes());
            std::memcpy(v.data(), s.data(), s.size_bytes());
        });
        a.save_blobs(blobs);
    }
    void restore(Agent& a) const
    {
        auto put = [&](std::string_view n, auto& x) {
            auto& t = [&]() -> auto& { if constexpr (requires { x.value; }) return x.value; else return x; }();
            const auto& v = tensors.at(std::string(n));
            REQUIRE(v.size() == t.size() * sizeof(float));
            std::memcpy(t.data(), v.data(), v.size());
        };
        a.visit_parameters(put);
        a.visit_buffers(put);
        a.visit_state([&](std::string_view n, auto s) {
            const auto& v = state.at(std::string(n));
            REQUIRE(v.size() == s.size_bytes());
            std::memcpy(s.data(), v.data(), v.size());
        });
        a.load_blobs(blobs);
    }
};

// 2 rollouts + updates of one agent with 4 environments, and of 2 data-parallel ranks with 2 each.
template <class Agent>
void check_two_ranks_are_one_agent(const rl::NavPpoConfig& base)
{
    rl::NavPpoConfig four = base, two = base;
    four.n_envs = 4, two.n_envs = 2;
    Agent whole(four, short_episodes(), 13, 96);
    Agent r0(two, short_episodes(), 13, 96), r1(two, short_episodes(), 13, 96);
    test::ThreadGroup group;
    std::thread other([&] {
        r1.distribute(group.rank(1));
        for (int k = 0; k < 2; ++k) r1.rollout([](std::uint64_t) {}), r1.update();
    });
    r0.distribute(group.rank(0));  // a collective (rank 0's parameters): both ranks at once
    std::size_t episodes = 0;
    for (int k = 0; k < 2; ++k) {
        r0.rollout([](std::uint64_t) {}), r0.update();
        whole.rollout([](std::uint64_t) {}), whole.update();
        CHECK(r0.finished_episodes().size() == whole.finished_episodes().size());
        episodes += whole.finished_episodes().size();
    }
    other.join();
    CHECK(episodes >= 4);  // 24-step rollouts, 20-step episodes: truncation and its bootstrap happened
    CHECK(r0.global_envs() == 4);
    CHECK(r0.steps() == whole.steps());
    CHECK(r0.buffer().rewards == whole.buffer().rewards);
    CHECK(r0.buffer().advantages == whole.buffer().advantages);
    CHECK(r1.buffer().observations == whole.buffer().observations);
    const Snapshot<Agent> sw(whole), s0(r0), s1(r1);  // parameters, optimiser and normalisers, replay logs
    CHECK(s0.tensors == sw.tensors);
    CHECK(s1.tensors == sw.tensors);
    CHECK(s0.state == sw.state);
    CHECK(s1.state == sw.state);
    CHECK(s0.blobs == sw.blobs);
    CHECK(r1.env(1).state().position == whole.env(3).state().position);  // rank 1's second env is global env 3
}
}  // namespace

TEST_CASE("NavPpo: 2 data-parallel ranks of 2 environments are one agent of 4, bit for bit")
{
    rl::NavPpoConfig c = small_config();
    c.ppo.n_steps = 24;
    c.ppo.normalize_observations = true;  // the statistics of every rank's observations, in environment order
    c.ppo.normalize_rewards = true;       // the return normaliser folds every environment's reward in order
    check_two_ranks_are_one_agent<rl::NavPpo<Env, Depth>>(c);
    check_two_ranks_are_one_agent<rl::NavPpo<Env, E2e>>(small_config());  // images gathered for the encoder's update
}

TEST_CASE("NavPpo: data-parallel auxiliary training keeps every rank's extractor the same, and sees every rank's frames")
{
    // Each rank trains on its share of every batch of the gathered frames; with BatchNorm the shares'
    // batch statistics differ from the whole batch's, so the comparison is between the ranks (the same
    // bits: one all-reduce, one AdamW step) and against the frame count of the 4-environment agent.
    using Agent = rl::NavPpo<Env, Fx>;
    rl::NavPpoConfig c = small_config();
    c.aux.batch = 4, c.aux.every = 4;
    Agent r0(c, short_episodes(), 21, 48), r1(c, short_episodes(), 21, 48);
    test::ThreadGroup rollout, aux;  // the asynchronous trainer's thread has a group of its own
    std::thread other([&] {
        r1.distribute(rollout.rank(1), aux.rank(1));
        for (int k = 0; k < 2; ++k) r1.rollout([](std::uint64_t) {}), r1.update();
    });
    r0.distribute(rollout.rank(0), aux.rank(0));
    for (int k = 0; k < 2; ++k) r0.rollout([](std::uint64_t) {}), r0.update();
    other.join();
    const Snapshot<Agent> s0(r0), s1(r1);
    CHECK(s0.tensors == s1.tensors);
    CHECK(s0.state == s1.state);
    CHECK(std::isfinite(r0.stats().aux_loss));
    Agent alone(c, short_episodes(), 21, 48);
    const Snapshot<Agent> before(alone);
    CHECK(s0.tensors != before.tensors);  // trained
    CHECK_THROWS_AS(alone.distribute(rollout.rank(0)), parallax::Error);  // an auxiliary extractor needs the trainer's group
}

TEST_CASE("NavPpo: a rollout and an update on [features, nav]")
{
    static_assert(rl::NavPpo<Env, Fx>::observation_dim == 64 + 7);
    rl::NavPpo<Env, Fx> agent(small_config(), short_episodes(1.0), 3, 48);
    std::uint64_t calls = 0;
    agent.rollout([&](std::uint64_t) { ++calls; });
    CHECK(calls == 12);
    CHECK(agent.steps() == 24);
    agent.update();
    const auto& st = agent.stats();
    CHECK(st.updates == 1);
    CHECK(std::isfinite(st.policy_loss));
    CHECK(std::isfinite(st.value_loss));
    CHECK(std::isfinite(st.aux_loss));  // 24 frames, an update every 4
    CHECK(st.episodes >= 2);            // 12 steps, 10-step limit: every env ended an episode
}

TEST_CASE("NavPpo: a run resumed from its state matches the uninterrupted run")
{
    using Agent = rl::NavPpo<Env, Fx>;
    Agent a(small_config(), short_episodes(), 5, 72);
    for (int k = 0; k < 2; ++k) {
        a.rollout([](std::uint64_t) {});
        a.update();
    }
    Agent b(small_config(), short_episodes(), 5, 72);
    b.rollout([](std::uint64_t) {});
    b.update();
    const Snapshot<Agent> snap(b);  // mid-episode: 12 of 20 steps
    Agent c(small_config(), short_episodes(), 5, 72);
    snap.restore(c);
    CHECK(c.steps() == b.steps());
    CHECK(c.env(1).state().position == b.env(1).state().position);
    c.rollout([](std::uint64_t) {});
    c.update();
    const Snapshot<Agent> sa(a), sc(c);
    CHECK(sa.tensors == sc.tensors);
    CHECK(sa.state == sc.state);
    CHECK(a.env(0).state().position == c.env(0).state().position);
}

TEST_CASE("NavPpo: the end-to-end encoder is trained by the PPO loss")
{
    rl::NavPpo<Env, E2e> agent(small_config(), short_episodes(), 7, 24);
    std::vector<float> before(agent.extractor().encoder.conv1.conv0.weight.value.data(),
                              agent.extractor().encoder.conv1.conv0.weight.value.data() + 8);
    agent.rollout([](std::uint64_t) {});
    agent.update();
    std::vector<float> after(agent.extractor().encoder.conv1.conv0.weight.value.data(),
                             agent.extractor().encoder.conv1.conv0.weight.value.data() + 8);
    CHECK(before != after);
    CHECK(std::isfinite(agent.stats().policy_loss));
}

TEST_CASE("NavPpo: deterministic and masked evaluation")
{
    rl::NavPpo<Env, Fx> agent(small_config(), short_episodes(), 9, 24);
    agent.rollout([](std::uint64_t) {});
    const auto a = agent.evaluate(3, 77, {}, true);
    const auto b = agent.evaluate(3, 77, {}, true);
    REQUIRE(a.size() == 3);
    for (std::size_t k = 0; k < 3; ++k) {
        CHECK(a[k].episode_return == b[k].episode_return);
        CHECK(a[k].steps > 0);
        CHECK(a[k].path.size() == a[k].steps + 1);
        CHECK(a[k].progress >= 0.0);
        CHECK(a[k].progress <= 1.0);
    }
    const auto img = agent.evaluate(3, 77, {rl::NavMask::Kind::image, 0});
    const auto nav = agent.evaluate(3, 77, {rl::NavMask::Kind::nav, 0});
    CHECK(img.size() == 3);
    bool differs = false;
    for (std::size_t k = 0; k < 3; ++k) differs |= nav[k].episode_return != a[k].episode_return;
    CHECK(differs);  // the goal's x in the body frame drives the policy's first layer
    CHECK_THROWS_AS(agent.evaluate(1, 77, {rl::NavMask::Kind::nav, 7}), parallax::Error);
}

TEST_CASE("NavPpo: the asynchronous auxiliary schedule gives the same numbers twice, and differs from the synchronous one")
{
    using Agent = rl::NavPpo<Env, Fx>;
    auto run = [](const char* schedule) {
        auto cfg = small_config();
        cfg.aux_schedule = schedule;
        ThreadPool pool(2);
        Agent a(cfg, short_episodes(), 11, 72, &pool);
        for (int k = 0; k < 2; ++k) {
            a.rollout([](std::uint64_t) {});
            a.update();
        }
        CHECK(std::isfinite(a.stats().aux_loss));
        return Snapshot<Agent>(a);
    };
    const auto x = run("async"), y = run("async"), z = run("sync");
    CHECK(x.tensors == y.tensors);
    CHECK(x.state == y.state);
    CHECK(x.tensors != z.tensors);  // the policy saw staler features, so it acted differently
    auto bad = small_config();
    bad.aux_schedule = "sometimes";
    CHECK_THROWS_AS(Agent(bad, short_episodes(), 11, 72), parallax::Error);
}

TEST_CASE("NavPpo: the ground-truth-depth agent observes the left frame's min-pooled depth")
{
    using Agent = rl::NavPpo<Env, Depth>;
    static_assert(Agent::privileged && !Agent::auxiliary && Agent::feature_size == 64);
    Agent agent(small_config(), short_episodes(), 13, 24);
    // Written out by hand: the nearest depth in each 2x2 block of env 0's first frame, over 30 m, capped at 1.
    const auto& d = agent.env(0).left_frame().depth;
    std::vector<float> want(64);
    for (std::size_t by = 0; by < 8; ++by)
        for (std::size_t bx = 0; bx < 8; ++bx) {
            float m = 30.f;
            for (std::size_t y = 2 * by; y < 2 * by + 2; ++y)
                for (std::size_t x = 2 * bx; x < 2 * bx + 2; ++x) m = std::min(m, d[y * 16 + x]);
            want[by * 8 + bx] = m / 30.f;
        }
    agent.rollout([](std::uint64_t) {});
    const float* obs = agent.buffer().observations.data();  // step 0, env 0
    for (std::size_t k = 0; k < 64; ++k) CHECK(obs[k] == doctest::Approx(want[k]));
    agent.update();
    CHECK(std::isfinite(agent.stats().policy_loss));
    CHECK(std::isnan(agent.stats().aux_loss));  // nothing auxiliary is trained
}

TEST_CASE("NavPpo: reward scaling divides by the running std of the discounted return and survives a resume")
{
    using Agent = rl::NavPpo<Env, Depth>;
    auto cfg = small_config();
    Agent raw(cfg, short_episodes(), 17, 48);
    cfg.ppo.normalize_rewards = true;
    Agent scaled(cfg, short_episodes(), 17, 48);
    raw.rollout([](std::uint64_t) {});
    scaled.rollout([](std::uint64_t) {});
    // Same actions in the first rollout (same seed, same policy): recompute the scaling by hand.
    const auto& r = raw.buffer().rewards;
    const auto& s = scaled.buffer().rewards;
    std::vector<double> disc(2, 0.0);
    double count = 0, mean = 0, m2 = 0;
    for (std::size_t i = 0; i < r.size(); ++i) {
        const std::size_t e = i % 2;
        disc[e] = 0.99 * disc[e] + r[i];
        count += 1;
        const double delta = disc[e] - mean;
        mean += delta / count;
        m2 += delta * (disc[e] - mean);
        if (raw.buffer().done[i]) disc[e] = 0;
        const double var = count > 1 ? m2 / count : 1.0;
        if (raw.buffer().done[i]) continue;  // a truncated step also carries gamma * V(final): compare the others
        CHECK(s[i] == doctest::Approx(std::clamp(r[i] / std::sqrt(var + 1e-8), -10.0, 10.0)).epsilon(1e-5));
    }
    scaled.update();
    const Snapshot<Agent> snap(scaled);
    Agent resumed(cfg, short_episodes(), 17, 48);
    snap.restore(resumed);
    scaled.rollout([](std::uint64_t) {});
    resumed.rollout([](std::uint64_t) {});
    CHECK(scaled.buffer().rewards == resumed.buffer().rewards);
}

TEST_CASE("NavPpo: observation normalisation maps the collected observations to zero mean and survives a resume")
{
    using Agent = rl::NavPpo<Env, Depth>;
    auto cfg = small_config();
    cfg.ppo.normalize_observations = true;
    Agent a(cfg, short_episodes(), 19, 48);
    a.rollout([](std::uint64_t) {});
    // The statistics move with every batch, but the first batch (2 environments at spawn, after the
    // prior's weight of 1e-4) maps each dimension's two values symmetrically about 0, at most 1 away.
    const float* o = a.buffer().observations.data();
    const std::size_t dim = Agent::observation_dim;
    std::size_t differing = 0;
    for (std::size_t k = 0; k < dim; ++k) {
        CHECK(std::abs(o[k] + o[dim + k]) < 0.05f);
        CHECK(std::abs(o[k]) <= 1.0001f);
        differing += std::abs(o[k]) > 0.9f;
    }
    CHECK(differing > 0);
    a.update();
    const Snapshot<Agent> snap(a);
    Agent b(cfg, short_episodes(), 19, 48);
    snap.restore(b);
    a.rollout([](std::uint64_t) {});
    b.rollout([](std::uint64_t) {});
    CHECK(a.buffer().observations == b.buffer().observations);
}
