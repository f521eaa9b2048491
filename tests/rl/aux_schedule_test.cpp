#include "parallax/rl/aux_schedule.hpp"

#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/rl/feature_extractor.hpp"

#include <doctest/doctest.h>

#include <cstring>
#include <vector>

using namespace parallax;

using Fx = rl::AuxFeatureExtractor<CnnEncoderDecoder<Shape<16, 16, 3>, 4>, rl::AuxTask::view_synthesis>;

namespace {
// Random frames: left, right (RGB8) and depth, the same for every caller of the same k.
struct Frames {
    std::vector<std::uint8_t> left, right;
    std::vector<float> depth;
};
Frames frame(std::uint64_t k)
{
    Rng r(100 + k);
    Frames f{std::vector<std::uint8_t>(16 * 16 * 3), std::vector<std::uint8_t>(16 * 16 * 3), std::vector<float>(16 * 16)};
    for (auto& v : f.left) v = std::uint8_t(r.below(256));
    for (auto& v : f.right) v = std::uint8_t(r.below(256));
    for (auto& v : f.depth) v = r.uniform(0.5f, 40.f);
    return f;
}
std::vector<float> weights(Fx& fx)
{
    std::vector<float> w;
    fx.visit_parameters([&](auto, auto& p) { w.insert(w.end(), p.value.data(), p.value.data() + p.value.size()); });
    fx.visit_buffers([&](auto, auto& t) { w.insert(w.end(), t.data(), t.data() + t.size()); });
    return w;
}
// Feeds `rollouts` x 12 frames through a schedule, finishing after each rollout; returns the extractor's weights.
std::vector<float> train(bool async, std::size_t rollouts, std::vector<std::vector<float>>* after_each = nullptr)
{
    Fx fx;
    Rng init(3);
    fx.init(init);
    rl::AuxTrainerConfig cfg;
    cfg.every = 4;
    cfg.batch = 4;
    ThreadPool pool(1);
    rl::AuxSchedule<Fx> aux(fx, cfg, 100, 42, async, 1, &pool);
    for (std::size_t r = 0; r < rollouts; ++r) {
        aux.begin(12);
        for (std::size_t k = 0; k < 12; ++k) {
            const Frames f = frame(r * 12 + k);
            aux.add(f.left.data(), f.right.data(), f.depth.data());
        }
        aux.finish();
        CHECK(aux.trainer().updates() == 3 * (r + 1));
        if (after_each) after_each->push_back(weights(fx));
    }
    return weights(fx);
}
}  // namespace

TEST_CASE("AuxSchedule: the asynchronous trainer makes the synchronous trainer's updates, bit for bit")
{
    std::vector<std::vector<float>> sync_steps, async_steps;
    const auto s = train(false, 2, &sync_steps);
    const auto a = train(true, 2, &async_steps);
    REQUIRE(s.size() == a.size());
    CHECK(s == a);                          // after finish() the policy's extractor holds the trained weights
    CHECK(sync_steps[0] == async_steps[0]);  // also at the first swap point
    CHECK(sync_steps[0] != sync_steps[1]);   // and the second rollout did train
    CHECK(train(true, 2) == a);              // the same seed twice: the same numbers
}

TEST_CASE("AuxSchedule: the policy's extractor changes only in finish()")
{
    Fx fx;
    Rng init(3);
    fx.init(init);
    const auto before = weights(fx);
    rl::AuxTrainerConfig cfg;
    cfg.every = 4;
    cfg.batch = 4;
    rl::AuxSchedule<Fx> aux(fx, cfg, 100, 42, true, 1, nullptr);
    aux.begin(8);
    for (std::size_t k = 0; k < 8; ++k) {
        const Frames f = frame(k);
        aux.add(f.left.data(), f.right.data(), f.depth.data());
    }
    CHECK(weights(fx) == before);  // the trainer works on its own copy
    aux.finish();
    CHECK(weights(fx) != before);
    CHECK(aux.trainer().updates() == 2);
    const auto [busy, wait] = aux.take_times();
    CHECK(busy > 0);
    CHECK(wait >= 0);
}

TEST_CASE("AuxSchedule: more frames than announced are refused; an abandoned rollout does not hang")
{
    Fx fx;
    Rng init(3);
    fx.init(init);
    rl::AuxTrainerConfig cfg;
    {
        rl::AuxSchedule<Fx> aux(fx, cfg, 100, 42, true, 1, nullptr);
        aux.begin(1);
        const Frames f = frame(0);
        aux.add(f.left.data(), f.right.data(), f.depth.data());
        CHECK_THROWS_AS(aux.add(f.left.data(), f.right.data(), f.depth.data()), parallax::Error);
        aux.finish();
    }
    {
        rl::AuxSchedule<Fx> aux(fx, cfg, 100, 42, true, 1, nullptr);
        aux.begin(10);
        const Frames f = frame(0);
        aux.add(f.left.data(), f.right.data(), f.depth.data());
    }  // destroyed mid-rollout (the caller threw): the worker stops instead of waiting for 9 more frames
    CHECK(true);
}
