// parallax/render/material.hpp: surface colour, solid or procedural (checker, value noise).
//
// Textures are functions of the world point, so both eyes of a stereo rig (and every frame) see the
// same surface, and no texture memory or UV mapping is needed. A texture uses the two world axes of
// the plane the surface normal is closest to (floor: x, y; wall: x, z or y, z), which keeps checker
// edges crisp on axis-aligned faces. Colours are linear RGB in [0, 1].
//   auto floor = parallax::render::Material::checker({0.55f, 0.55f, 0.5f}, {0.4f, 0.4f, 0.38f}, 2.f);
//   Eigen::Vector3f a = floor.albedo({1.f, 2.f, 0.f}, Eigen::Vector3f::UnitZ());
#pragma once

#include <Eigen/Core>
#include "parallax/core/detail/simd_include.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace parallax::render {

enum class Texture : std::uint8_t { solid, checker, noise };

namespace detail {
// Finishes a lattice key into a value in [0, 1): one multiply-xorshift round.
inline float lattice_value(std::uint32_t h) noexcept
{
    h = (h ^ (h >> 15)) * 0x2C1B3C6Du;
    h ^= h >> 12;
    return float(h >> 8) * 0x1.0p-24f;
}
inline float lattice_hash(std::int32_t ix, std::int32_t iy, std::uint32_t seed) noexcept
{
    return lattice_value((std::uint32_t(ix) * 0x8DA6B343u) ^ (std::uint32_t(iy) * 0xD8163841u) ^ seed);
}
// Value noise in [0, 1): hashed lattice values, smoothstep-blended (Perlin 1985 without gradients).
// The four corner keys share their products (k(x+1) = k(x) + K), which halves the hashing cost.
inline float value_noise(float x, float y, std::uint32_t seed) noexcept
{
    const float fx = std::floor(x), fy = std::floor(y);
    float tx = x - fx, ty = y - fy;
    tx = tx * tx * (3.f - 2.f * tx);
    ty = ty * ty * (3.f - 2.f * ty);
    const std::uint32_t kx = std::uint32_t(std::int32_t(fx)) * 0x8DA6B343u, kx1 = kx + 0x8DA6B343u;
    const std::uint32_t ky = (std::uint32_t(std::int32_t(fy)) * 0xD8163841u) ^ seed, ky1 = ((std::uint32_t(std::int32_t(fy)) + 1u) * 0xD8163841u) ^ seed;
    const float a = lattice_value(kx ^ ky), b = lattice_value(kx1 ^ ky);
    const float c = lattice_value(kx ^ ky1), d = lattice_value(kx1 ^ ky1);
    const float ab = a + tx * (b - a);
    return ab + ty * ((c + tx * (d - c)) - ab);
}
// Fractal sum in [0, 1) at (s, t) in cells: octave o (cell scale / 2^o, amplitude 1 / 2^o) is kept
// while o < octaves and its cell spans at least two footprints (Nyquist; octave 0 always).
inline float fractal_noise(float s, float t, std::uint32_t seed, int octaves, float scale, float footprint) noexcept
{
    float sum = 0.f, amplitude = 1.f, total = 0.f;
    float cell = scale;
    for (int o = 0; o < octaves && (o == 0 || cell >= 2.f * footprint); ++o, cell *= 0.5f) {
        sum += amplitude * value_noise(s, t, seed + std::uint32_t(o) * 0x9E3779B9u);
        total += amplitude;
        amplitude *= 0.5f;
        s *= 2.f;
        t *= 2.f;
    }
    return sum / total;
}

// fractal_noise on one batch of points, one point per lane (x, y in cells, octaves an integer as
// float, two_footprint = 2 x footprint). Lanes whose octaves are 0 come out as NaN (0 / 0); callers
// mask them off.
template <class Arch>
inline xsimd::batch<float, Arch> fractal_noise_batch(xsimd::batch<float, Arch> x, xsimd::batch<float, Arch> y,
                                                     xsimd::batch<std::uint32_t, Arch> seed, xsimd::batch<float, Arch> octaves,
                                                     xsimd::batch<float, Arch> cell, xsimd::batch<float, Arch> two_footprint) noexcept
{
    using B = xsimd::batch<float, Arch>;
    using U = xsimd::batch<std::uint32_t, Arch>;
    using I = xsimd::batch<std::int32_t, Arch>;
    const auto lattice = [](U h) {
        h = (h ^ (h >> 15)) * U(0x2C1B3C6Du);
        h ^= h >> 12;
        return xsimd::to_float(xsimd::bitwise_cast<I>(h >> 8)) * B(0x1.0p-24f);  // h >> 8 < 2^24: exact
    };
    const B zero(0.f), half(0.5f), two(2.f), three(3.f);
    B sum = zero, total = zero, amplitude(1.f);
    for (int o = 0;; ++o) {
        auto keep = B(float(o)) < octaves;
        if (o > 0) keep = keep & (cell >= two_footprint);
        if (xsimd::none(keep)) break;  // octaves are kept as a prefix: none later either
        const B fx = xsimd::floor(x), fy = xsimd::floor(y);
        B tx = x - fx, ty = y - fy;
        tx = tx * tx * (three - two * tx);
        ty = ty * ty * (three - two * ty);
        const U ix = xsimd::bitwise_cast<U>(xsimd::to_int(fx)), iy = xsimd::bitwise_cast<U>(xsimd::to_int(fy));
        const U so = seed + U(std::uint32_t(o) * 0x9E3779B9u);
        const U kx = ix * U(0x8DA6B343u), kx1 = kx + U(0x8DA6B343u);
        const U ky = (iy * U(0xD8163841u)) ^ so, ky1 = ((iy + U(1u)) * U(0xD8163841u)) ^ so;
        const B a = lattice(kx ^ ky), b = lattice(kx1 ^ ky), c = lattice(kx ^ ky1), d = lattice(kx1 ^ ky1);
        const B ab = a + tx * (b - a);
        const B v = ab + ty * ((c + tx * (d - c)) - ab);
        sum = xsimd::select(keep, sum + amplitude * v, sum);
        total = xsimd::select(keep, total + amplitude, total);
        amplitude *= half;
        x *= two;
        y *= two;
        cell *= half;
    }
    return sum / total;
}

// fractal_noise over n points at once, one point per SIMD lane (Arch = xsimd::unavailable: the
// scalar reference above). The arrays are (n rounded up to 16): lanes past n are computed and ignored.
// two_footprint is 2 x footprint, octaves an integer as float.
template <class Arch>
inline void fractal_noise_span(const float* s, const float* t, const std::uint32_t* seed, const float* octaves,
                               const float* scale, const float* two_footprint, float* out, std::size_t n) noexcept
{
    if constexpr (std::is_same_v<Arch, xsimd::unavailable>) {
        for (std::size_t i = 0; i < n; ++i)
            out[i] = fractal_noise(s[i], t[i], seed[i], int(octaves[i]), scale[i], 0.5f * two_footprint[i]);
    } else {
        using B = xsimd::batch<float, Arch>;
        using U = xsimd::batch<std::uint32_t, Arch>;
        static_assert(B::size <= 16, "parallax::render::fractal_noise_span: batches wider than 16 lanes overrun the padding");
        for (std::size_t i = 0; i < n; i += B::size)
            fractal_noise_batch<Arch>(B::load_unaligned(s + i), B::load_unaligned(t + i), U::load_unaligned(seed + i),
                                      B::load_unaligned(octaves + i), B::load_unaligned(scale + i),
                                      B::load_unaligned(two_footprint + i))
                .store_unaligned(out + i);
    }
}
}  // namespace detail

struct Material {
    Eigen::Vector3f colour{0.7f, 0.7f, 0.7f};   // solid colour; checker's first squares; noise's bright end
    Eigen::Vector3f colour2{0.4f, 0.4f, 0.4f};  // checker's other squares; noise's dark end
    Texture texture = Texture::solid;
    float scale = 1.f;        // checker square or noise cell, metres
    int octaves = 2;          // noise: octaves of fractal sum, each half the size
    std::uint32_t seed = 0;   // noise: which pattern
    bool two_sided = false;   // drawn from behind as well (no back-face culling), lit on the side seen

    static Material solid(const Eigen::Vector3f& c) { return {c, c, Texture::solid, 1.f, 1, 0, false}; }
    static Material checker(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float square)
    {
        return {a, b, Texture::checker, square, 1, 0, false};
    }
    static Material noise(const Eigen::Vector3f& bright, const Eigen::Vector3f& dark, float cell, int octaves = 2,
                          std::uint32_t seed = 0)
    {
        return {bright, dark, Texture::noise, cell, octaves, seed, false};
    }

    // Colour at world point p on a surface with normal n. `footprint` (metres one pixel covers there)
    // drops noise octaves with cells under two pixels: they would only alias (Nyquist), and they cost the most.
    Eigen::Vector3f albedo(const Eigen::Vector3f& p, const Eigen::Vector3f& n, float footprint = 0.f) const noexcept
    {
        if (texture == Texture::solid) return colour;
        const float ax = std::abs(n.x()), ay = std::abs(n.y()), az = std::abs(n.z());
        float s, t;  // the two in-plane world coordinates
        if (az >= ax && az >= ay) s = p.x(), t = p.y();
        else if (ay >= ax) s = p.x(), t = p.z();
        else s = p.y(), t = p.z();
        const float inv = 1.f / scale;
        s *= inv;
        t *= inv;
        if (texture == Texture::checker) {
            const auto parity = (std::int64_t(std::floor(s)) + std::int64_t(std::floor(t))) & 1;
            return parity ? colour2 : colour;
        }
        const float w = detail::fractal_noise(s, t, seed, octaves, scale, footprint);
        return colour2 + w * (colour - colour2);
    }
};

}  // namespace parallax::render
