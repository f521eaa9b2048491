// parallax/optim/schedule.hpp: learning-rate schedules as pure functions of the step.
//
// WarmupCosineLr is timm 0.4.12's CosineLRScheduler as the thesis code calls it (SPEC §2): linear
// warmup from warmup_lr to base_lr over W steps, then min + (base - min)(1 + cos(pi t / T)) / 2 with t
// NOT shifted by W (so lr jumps down at t = W), min_lr from T on; `shifted` runs the cosine over t - W
// in [0, T - W] instead (no jump). ExponentialLr goes from `from` to `to` over N steps by a constant
// factor (the auxiliary task's 1e-3 -> 1e-6, SPEC §4.5). Each struct is a JSON config (`fields`).
//   parallax::optim::WarmupCosineLr s{.base_lr = 5e-4, .warmup_lr = 5e-7, .min_lr = 5e-6, .warmup_steps = 56500, .total_steps = 339000};
//   opt.set_lr(s(t));   // before the step, as main.py calls step_update(t)
#pragma once

#include "parallax/config.hpp"

#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>

namespace parallax::optim {

struct ConstantLr {
    double lr = 1e-3;

    double operator()(std::uint64_t) const noexcept { return lr; }
    template <class V>
    void fields(V& v)
    {
        v("lr", lr);
    }
};

struct WarmupCosineLr {
    double base_lr = 5e-4;    // SPEC §2 defaults (thesis code)
    double warmup_lr = 5e-7;
    double min_lr = 5e-6;
    std::uint64_t warmup_steps = 0;  // W
    std::uint64_t total_steps = 1;   // T
    bool shifted = false;            // false: timm warmup_prefix=False (the thesis code)

    double operator()(std::uint64_t t) const
    {
        PARALLAX_ASSERT(total_steps > 0, "parallax::optim::WarmupCosineLr: total_steps must be > 0");
        if (t < warmup_steps)  // timm: warmup_lr_init + t * (base - warmup_lr_init) / warmup_t
            return warmup_lr + double(t) * ((base_lr - warmup_lr) / double(warmup_steps));
        if (t >= total_steps) return min_lr;
        const double phase = shifted ? double(t - warmup_steps) / double(total_steps - warmup_steps)
                                     : double(t) / double(total_steps);
        return min_lr + 0.5 * (base_lr - min_lr) * (1.0 + std::cos(std::numbers::pi * phase));
    }
    template <class V>
    void fields(V& v)
    {
        v("base_lr", base_lr);
        v("warmup_lr", warmup_lr);
        v("min_lr", min_lr);
        v("warmup_steps", warmup_steps);
        v("total_steps", total_steps);
        v("shifted", shifted);
    }
};

// lr_k = from * (to / from)^(k / N) for k <= N, `to` after: the factor (to / from)^(1/N) per step.
struct ExponentialLr {
    double from = 1e-3;
    double to = 1e-6;
    std::uint64_t steps = 1;  // N

    double operator()(std::uint64_t k) const
    {
        PARALLAX_ASSERT(steps > 0 && from > 0 && to > 0,
                        "parallax::optim::ExponentialLr: from, to and steps must be > 0");
        if (k >= steps) return to;
        return from * std::pow(to / from, double(k) / double(steps));
    }
    // The constant per-step factor (0.999993092 for 1e-3 -> 1e-6 over 1e6 steps).
    double factor() const { return std::pow(to / from, 1.0 / double(steps)); }
    template <class V>
    void fields(V& v)
    {
        v("from", from);
        v("to", to);
        v("steps", steps);
    }
};

// One of the three, picked in a config: {"kind": "warmup_cosine", "warmup_cosine": {...}}.
struct LrSchedule {
    std::string kind = "constant";  // "constant" | "warmup_cosine" | "exponential"
    ConstantLr constant;
    WarmupCosineLr warmup_cosine;
    ExponentialLr exponential;

    double operator()(std::uint64_t t) const
    {
        if (kind == "constant") return constant(t);
        if (kind == "warmup_cosine") return warmup_cosine(t);
        PARALLAX_ASSERT(kind == "exponential",
                        "parallax::optim::LrSchedule: kind must be \"constant\", \"warmup_cosine\" or \"exponential\"");
        return exponential(t);
    }
    template <class V>
    void fields(V& v)
    {
        v("kind", kind);
        v("constant", constant);
        v("warmup_cosine", warmup_cosine);
        v("exponential", exponential);
    }
};

}  // namespace parallax::optim
