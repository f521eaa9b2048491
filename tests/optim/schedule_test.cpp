#include "parallax/optim/schedule.hpp"

#include "parallax/io/json_config.hpp"
#include "parallax/optim/adamw.hpp"
#include "parallax/optim/losses.hpp"

#include "golden.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax::optim;

namespace {
WarmupCosineLr from_golden(const nlohmann::json& c)
{
    return {.base_lr = c.at("base_lr"), .warmup_lr = c.at("warmup_lr"), .min_lr = c.at("min_lr"),
            .warmup_steps = c.at("warmup_steps"), .total_steps = c.at("total_steps"), .shifted = c.at("shifted")};
}
void check_points(const auto& schedule, const nlohmann::json& points)
{
    REQUIRE(points.size() > 5);
    for (const auto& p : points) {
        const auto t = p[0].get<std::uint64_t>();
        const double want = p[1].get<double>();
        INFO("t = " << t);
        CHECK(std::abs(schedule(t) - want) <= 1e-12 * want);
    }
}
}  // namespace

TEST_CASE("WarmupCosineLr: the timm form the thesis code runs (golden, formula of SPEC §2)")
{
    const auto& c = optim_test::golden().at("schedules").at("warmup_cosine");
    check_points(from_golden(c), c.at("points"));
}

TEST_CASE("WarmupCosineLr: the shifted form (golden, cross-checked with LinearLR + CosineAnnealingLR)")
{
    const auto& c = optim_test::golden().at("schedules").at("warmup_cosine_shifted");
    CHECK(c.at("torch_cross_check_worst_rel").get<double>() < 1e-9);
    check_points(from_golden(c), c.at("points"));
}

TEST_CASE("WarmupCosineLr: hand-checked thesis numbers")
{
    // Eigen split: T = 339,000, W = 56,500 (SPEC §2); lr jumps at W to 4.67e-4 (W/T = 1/6).
    const WarmupCosineLr s{.warmup_steps = 56500, .total_steps = 339000};
    CHECK(s(0) == 5e-7);
    CHECK(s(56499) == doctest::Approx(5e-7 + 56499 * (5e-4 - 5e-7) / 56500).epsilon(1e-14));
    CHECK(s(56500) == doctest::Approx(4.67e-4).epsilon(1e-3));
    CHECK(s(56500) < s(56499));
    CHECK(s(339000 / 2) == doctest::Approx(5e-6 + 0.5 * (5e-4 - 5e-6)).epsilon(1e-14));
    CHECK(s(339000) == 5e-6);
    CHECK(s(1u << 30) == 5e-6);
    WarmupCosineLr shifted = s;
    shifted.shifted = true;
    CHECK(shifted(56500) == doctest::Approx(5e-4).epsilon(1e-14));  // no jump
    CHECK(shifted(56500 + (339000 - 56500) / 2) == doctest::Approx(5e-6 + 0.5 * (5e-4 - 5e-6)).epsilon(1e-14));
    // No warmup: the cosine starts at base_lr.
    const WarmupCosineLr plain{.base_lr = 1.0, .min_lr = 0.0, .warmup_steps = 0, .total_steps = 4};
    CHECK(plain(0) == 1.0);
    CHECK(plain(2) == doctest::Approx(0.5).epsilon(1e-15));
}

TEST_CASE("ExponentialLr: golden points, ExponentialLR cross-check, the SPEC factor")
{
    const auto& c = optim_test::golden().at("schedules").at("exponential");
    CHECK(c.at("torch_cross_check_worst_rel").get<double>() < 1e-9);
    const ExponentialLr s{.from = c.at("from"), .to = c.at("to"), .steps = c.at("steps")};
    check_points(s, c.at("points"));
    CHECK(s.factor() == doctest::Approx(c.at("factor").get<double>()).epsilon(1e-15));
    // SPEC §4.5: 1e-3 -> 1e-6 over 1e6 updates is gamma = 0.999993092.
    const ExponentialLr aux{.from = 1e-3, .to = 1e-6, .steps = 1000000};
    CHECK(aux.factor() == doctest::Approx(0.999993092).epsilon(1e-9));
    CHECK(aux(1000000) == 1e-6);
    CHECK(aux(500000) == doctest::Approx(std::sqrt(1e-3 * 1e-6)).epsilon(1e-12));
}

TEST_CASE("LrSchedule: picks a kind at run time and rejects unknown kinds")
{
    LrSchedule s;
    CHECK(s(123) == 1e-3);
    s.kind = "exponential";
    s.exponential = {.from = 1.0, .to = 0.01, .steps = 2};
    CHECK(s(1) == doctest::Approx(0.1).epsilon(1e-15));
    s.kind = "warmup_cosine";
    s.warmup_cosine = {.base_lr = 1.0, .warmup_lr = 0.0, .min_lr = 0.0, .warmup_steps = 10, .total_steps = 20};
    CHECK(s(5) == doctest::Approx(0.5).epsilon(1e-15));
    s.kind = "cosine";
    CHECK_THROWS_AS(s(0), parallax::Error);
    CHECK_THROWS_AS((ExponentialLr{.from = 0.0})(0), parallax::Error);
    // `fields` names every member once (the JSON config visitor of io/).
    std::vector<std::string> names;
    auto v = [&](const char* name, auto&) { names.emplace_back(name); };
    s.fields(v);
    CHECK(names == std::vector<std::string>{"kind", "constant", "warmup_cosine", "exponential"});
}

namespace {
// A trainer's config, as an example program would declare it.
struct TrainConfig {
    AdamWOptions optim;
    LrSchedule lr;
    LossConfig loss;
    template <class V>
    void fields(V& v)
    {
        v("optim", optim);
        v("lr", lr);
        v("loss", loss);
    }
};
}  // namespace

TEST_CASE("LrSchedule, AdamWOptions, LossConfig: read from JSON with io/json_config.hpp")
{
    const auto cfg = parallax::io::config_from_string<TrainConfig>(R"({
        "optim": {"lr": 5e-4, "weight_decay": 0.05},
        "lr": {"kind": "warmup_cosine", "warmup_cosine": {"warmup_steps": 10, "total_steps": 60, "shifted": true}},
        "loss": {"kind": "l1"}})");
    CHECK(cfg.optim.lr == 5e-4);
    CHECK(cfg.optim.eps == 1e-8);  // default kept
    CHECK(cfg.lr.kind == "warmup_cosine");
    CHECK(cfg.lr(10) == doctest::Approx(5e-4).epsilon(1e-15));
    CHECK(cfg.lr(60) == 5e-6);
    CHECK(cfg.loss.kind == "l1");
    CHECK_THROWS_AS(parallax::io::config_from_string<TrainConfig>(R"({"lr": {"warmup_cosine": {"warmup": 3}}})"),
                    parallax::io::Error);
}
