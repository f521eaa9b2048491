// parallax/core/random.hpp: seeded random streams that split, so results depend on the seed only.
//
// Rng is xoshiro256** (Blackman & Vigna 2018) seeded through splitmix64. `split(k)` derives stream k
// from this stream's *key*, not from its position, so sample 17's noise is the same whether one
// thread or eight draw it, and whatever was drawn before. Use one split per sample, environment or
// layer call; never share one Rng between threads.
//   parallax::Rng rng(42);
//   float z = rng.split(sample).normal();
#pragma once

#include "parallax/core/tensor.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

namespace parallax {

class Rng {
public:
    explicit Rng(std::uint64_t seed = 0) : key_(mix(seed ^ 0x9E3779B97F4A7C15ull)) { seed_state(); }

    // An independent stream, a pure function of (this stream's key, k).
    Rng split(std::uint64_t k) const
    {
        Rng r;
        r.key_ = mix(key_ ^ mix(k + 0xD1B54A32D192ED03ull));
        r.seed_state();
        return r;
    }
    std::uint64_t key() const noexcept { return key_; }

    std::uint64_t next_u64() noexcept
    {
        const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
        const std::uint64_t t = s_[1] << 17;
        s_[2] ^= s_[0];
        s_[3] ^= s_[1];
        s_[1] ^= s_[2];
        s_[0] ^= s_[3];
        s_[2] ^= t;
        s_[3] = rotl(s_[3], 45);
        return result;
    }
    std::uint32_t next_u32() noexcept { return static_cast<std::uint32_t>(next_u64() >> 32); }

    // Uniform in [0, 1) with 24 (float) or 53 (double) random bits.
    float uniform() noexcept { return static_cast<float>(next_u64() >> 40) * 0x1.0p-24f; }
    double uniform_double() noexcept { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
    float uniform(float lo, float hi) noexcept { return lo + (hi - lo) * uniform(); }
    double uniform_double(double lo, double hi) noexcept { return lo + (hi - lo) * uniform_double(); }

    // Uniform integer in [0, n), unbiased (Lemire 2019).
    std::uint64_t below(std::uint64_t n) noexcept
    {
        if (n <= 1) return 0;
        __uint128_t m = static_cast<__uint128_t>(next_u64()) * n;
        auto low = static_cast<std::uint64_t>(m);
        if (low < n) {
            const std::uint64_t threshold = (0 - n) % n;
            while (low < threshold) {
                m = static_cast<__uint128_t>(next_u64()) * n;
                low = static_cast<std::uint64_t>(m);
            }
        }
        return static_cast<std::uint64_t>(m >> 64);
    }
    // Uniform integer in [lo, hi], both included.
    std::int64_t integer(std::int64_t lo, std::int64_t hi) noexcept
    {
        return lo + static_cast<std::int64_t>(below(static_cast<std::uint64_t>(hi - lo) + 1));
    }
    bool bernoulli(double p) noexcept { return uniform_double() < p; }

    // Box-Muller without a cached second value, so every draw consumes exactly two words.
    double normal_double(double mean = 0.0, double stddev = 1.0) noexcept
    {
        const double u1 = 1.0 - uniform_double();  // (0, 1]: log is finite
        const double u2 = uniform_double();
        return mean + stddev * std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
    }
    float normal(float mean = 0.f, float stddev = 1.f) noexcept
    {
        return static_cast<float>(normal_double(mean, stddev));
    }
    // Normal(mean, stddev) restricted to [lo, hi] (absolute bounds, as torch.nn.init.trunc_normal_),
    // by rejection; falls back to clamping if the interval holds almost no mass.
    float truncated_normal(float mean, float stddev, float lo, float hi) noexcept
    {
        for (int i = 0; i < 1000; ++i) {
            const double z = normal_double(mean, stddev);
            if (z >= lo && z <= hi) return static_cast<float>(z);
        }
        return std::clamp(mean, lo, hi);
    }

    template <class It>
    void shuffle(It first, It last) noexcept
    {
        const auto n = static_cast<std::uint64_t>(last - first);
        for (std::uint64_t i = n; i > 1; --i) std::swap(first[i - 1], first[below(i)]);
    }

    // The whole state, for checkpoints: a restored Rng continues the same sequence.
    struct State {
        std::uint64_t key;
        std::uint64_t s[4];
    };
    State state() const noexcept { return {key_, {s_[0], s_[1], s_[2], s_[3]}}; }
    void set_state(const State& st) noexcept
    {
        key_ = st.key;
        for (int i = 0; i < 4; ++i) s_[i] = st.s[i];
    }

    static constexpr std::uint64_t mix(std::uint64_t z) noexcept  // splitmix64's finaliser
    {
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }

private:
    static constexpr std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
    void seed_state() noexcept
    {
        std::uint64_t z = key_;
        for (auto& s : s_) {
            z += 0x9E3779B97F4A7C15ull;
            s = mix(z);
        }
    }

    std::uint64_t key_ = 0;
    std::uint64_t s_[4] = {};
};

// Fill helpers. Element i of the tensor draws from `rng` in order, so the result depends on the
// rng's state only.
template <class S, class T>
void fill_uniform(Tensor<S, T>& t, Rng& rng, T lo, T hi)
{
    for (auto& v : t) v = static_cast<T>(rng.uniform_double(lo, hi));
}
template <class S, class T>
void fill_normal(Tensor<S, T>& t, Rng& rng, T mean, T stddev)
{
    for (auto& v : t) v = static_cast<T>(rng.normal_double(mean, stddev));
}
template <class S, class T>
void fill_truncated_normal(Tensor<S, T>& t, Rng& rng, T mean, T stddev, T lo, T hi)
{
    for (auto& v : t) v = static_cast<T>(rng.truncated_normal(float(mean), float(stddev), float(lo), float(hi)));
}

}  // namespace parallax
