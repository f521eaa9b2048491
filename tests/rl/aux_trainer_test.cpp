#include "parallax/rl/aux_trainer.hpp"

#include "parallax/nets/cnn_encoder_decoder.hpp"
#include "parallax/rl/feature_extractor.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

using namespace parallax;

using Small = CnnEncoderDecoder<Shape<16, 16, 3>, 4>;
using Fx = rl::AuxFeatureExtractor<Small, rl::AuxTask::autoencoder>;

namespace {
struct Frames {
    std::vector<std::uint8_t> left, right;
    std::vector<float> depth;
};
Frames frame(std::uint64_t k)
{
    Rng r(k);
    Frames f{std::vector<std::uint8_t>(16 * 16 * 3), std::vector<std::uint8_t>(16 * 16 * 3), std::vector<float>(16 * 16, 3.f)};
    // One flat colour per frame: easy to reconstruct through a 1x1 bottleneck.
    const std::uint8_t c[3] = {std::uint8_t(r.below(256)), std::uint8_t(r.below(256)), std::uint8_t(r.below(256))};
    for (std::size_t i = 0; i < f.left.size(); ++i) f.left[i] = f.right[i] = c[i % 3];
    return f;
}
}  // namespace

TEST_CASE("AuxTrainer: one update per 8 frames, on the newest 8; the loss falls on repeated frames")
{
    Fx fx;
    Rng init(1);
    fx.init(init);
    rl::AuxTrainerConfig cfg;
    cfg.jitter = 0.0;
    cfg.lr_from = 3e-3;
    cfg.lr_to = 1e-3;
    rl::AuxTrainer<Fx> tr(fx, cfg, 40, 5);
    std::vector<Frames> fr;
    for (std::uint64_t k = 0; k < 8; ++k) fr.push_back(frame(k));
    for (int i = 0; i < 7; ++i) {
        tr.add(fr[std::size_t(i)].left.data(), fr[std::size_t(i)].right.data(), fr[std::size_t(i)].depth.data());
        CHECK_FALSE(tr.step());
    }
    tr.add(fr[7].left.data(), fr[7].right.data(), fr[7].depth.data());
    CHECK(tr.step());
    CHECK_FALSE(tr.step());
    CHECK(tr.updates() == 1);
    const double first = tr.last_loss();
    for (int u = 0; u < 30; ++u) {
        for (const auto& f : fr) tr.add(f.left.data(), f.right.data(), f.depth.data());
        CHECK(tr.step());
    }
    CHECK(tr.updates() == 31);
    CHECK(tr.frames() == 8 * 31);
    MESSAGE("autoencoder loss " << first << " -> " << tr.last_loss());
    CHECK(tr.last_loss() < 0.8 * first);
    // ExponentialLr: 3e-3 * (1/3)^(31/40) after 31 updates.
    CHECK(tr.learning_rate() == doctest::Approx(3e-3 * std::pow(1.0 / 3.0, 31.0 / 40.0)));
}

TEST_CASE("AuxTrainer: its state restores the next update exactly")
{
    auto make = [](Fx& fx) {
        Rng init(1);
        fx.init(init);
        return rl::AuxTrainerConfig{};
    };
    Fx a, b;
    const auto cfg = make(a);
    make(b);
    rl::AuxTrainer<Fx> ta(a, cfg, 100, 9), tb(b, cfg, 100, 9);
    for (std::uint64_t k = 0; k < 20; ++k) {
        const Frames f = frame(k);
        ta.add(f.left.data(), f.right.data(), f.depth.data());
        ta.step();
    }
    // Copy a's parameters and trainer state into b.
    std::map<std::string, std::vector<float>> params;
    a.visit_parameters([&](std::string_view n, auto& p) { params[std::string(n)].assign(p.value.data(), p.value.data() + p.value.size()); });
    b.visit_parameters([&](std::string_view n, auto& p) { std::copy(params[std::string(n)].begin(), params[std::string(n)].end(), p.value.data()); });
    std::map<std::string, std::vector<unsigned char>> st;
    ta.visit_state([&](std::string_view n, auto s) {
        auto& v = st[std::string(n)];
        v.resize(s.size_bytes());
        std::memcpy(v.data(), s.data(), s.size_bytes());
    });
    tb.visit_state([&](std::string_view n, auto s) { std::memcpy(s.data(), st[std::string(n)].data(), s.size_bytes()); });
    a.visit_buffers([&](std::string_view n, auto& t) { params["buf." + std::string(n)].assign(t.data(), t.data() + t.size()); });
    b.visit_buffers([&](std::string_view n, auto& t) { std::copy(params["buf." + std::string(n)].begin(), params["buf." + std::string(n)].end(), t.data()); });
    CHECK(tb.updates() == ta.updates());
    for (std::uint64_t k = 20; k < 28; ++k) {
        const Frames f = frame(k);
        ta.add(f.left.data(), f.right.data(), f.depth.data());
        tb.add(f.left.data(), f.right.data(), f.depth.data());
        CHECK(ta.step() == tb.step());
    }
    CHECK(ta.last_loss() == tb.last_loss());
}
