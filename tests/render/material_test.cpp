// Procedural materials: checker squares on the surface's plane, value noise in range and continuous,
// both functions of the world point only.
#include "parallax/render/material.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace parallax::render;

TEST_CASE("Material: checker alternates every `scale` metres on the plane the normal picks")
{
    const Eigen::Vector3f a(1.f, 1.f, 1.f), b(0.f, 0.f, 0.f);
    const Material m = Material::checker(a, b, 2.f);
    const Eigen::Vector3f up = Eigen::Vector3f::UnitZ(), side = Eigen::Vector3f::UnitY();
    CHECK(m.albedo({0.5f, 0.5f, 0.f}, up) == a);
    CHECK(m.albedo({2.5f, 0.5f, 0.f}, up) == b);
    CHECK(m.albedo({2.5f, 2.5f, 0.f}, up) == a);
    CHECK(m.albedo({-0.5f, 0.5f, 0.f}, up) == b);
    // On the floor the height is ignored, so z rounding at z = 0 cannot flip squares.
    CHECK(m.albedo({0.5f, 0.5f, -1e-7f}, up) == m.albedo({0.5f, 0.5f, 1e-7f}, up));
    // On a wall facing y the squares run in x and z.
    CHECK(m.albedo({0.5f, 7.f, 0.5f}, side) == a);
    CHECK(m.albedo({0.5f, 7.f, 2.5f}, side) == b);
    CHECK(Material::solid(a).albedo({3.f, 4.f, 5.f}, up) == a);
}

TEST_CASE("Material: value noise stays between its colours, varies, and is continuous")
{
    const Eigen::Vector3f bright(0.8f, 0.6f, 0.4f), dark(0.2f, 0.1f, 0.0f);
    const Material m = Material::noise(bright, dark, 1.5f, 3, 7);
    const Eigen::Vector3f up = Eigen::Vector3f::UnitZ();
    float lo = 1.f, hi = 0.f;
    for (int i = 0; i < 400; ++i) {
        const Eigen::Vector3f p(0.37f * float(i), 0.11f * float(i % 17), 0.f);
        const Eigen::Vector3f c = m.albedo(p, up);
        for (int k = 0; k < 3; ++k) {
            CHECK(c[k] >= dark[k] - 1e-6f);
            CHECK(c[k] <= bright[k] + 1e-6f);
        }
        lo = std::min(lo, c.x());
        hi = std::max(hi, c.x());
        // Continuous: a millimetre away the colour barely changes.
        CHECK((m.albedo(p + Eigen::Vector3f(1e-3f, 0.f, 0.f), up) - c).norm() < 0.01f);
    }
    CHECK(hi - lo > 0.2f);
    Material other = m;
    other.seed = 8;
    CHECK(other.albedo({1.3f, 2.7f, 0.f}, up) != m.albedo({1.3f, 2.7f, 0.f}, up));
}

TEST_CASE("fractal_noise_span: the SIMD kernel matches the scalar reference lane by lane")
{
    // Points spread over +-300 cells (outdoor ground), mixed seeds, octave counts and footprints.
    constexpr std::size_t n = 203, cap = 208 + 16;
    float s[cap] = {}, t[cap] = {}, oct[cap] = {}, scale[cap] = {}, fp2[cap] = {}, simd[cap] = {}, ref[cap] = {};
    std::uint32_t seed[cap] = {};
    for (std::size_t i = 0; i < n; ++i) {
        s[i] = -300.f + 2.9557f * float(i);
        t[i] = 41.3f - 0.731f * float(i * 7 % 113);
        seed[i] = std::uint32_t(i) * 2654435761u;
        oct[i] = float(1 + i % 4);
        scale[i] = 0.25f + 0.5f * float(i % 5);
        fp2[i] = 0.01f * float(i % 50);  // from all octaves kept to octave 0 only
    }
    for (std::size_t i = n; i < cap; ++i) oct[i] = scale[i] = 1.f;
    detail::fractal_noise_span<xsimd::default_arch>(s, t, seed, oct, scale, fp2, simd, n);
    detail::fractal_noise_span<xsimd::unavailable>(s, t, seed, oct, scale, fp2, ref, n);
    int kept_some = 0;
    for (std::size_t i = 0; i < n; ++i) {
        CHECK(simd[i] == doctest::Approx(ref[i]).epsilon(1e-5));
        // The reference is the one albedo uses: the fractal sum written out here for two octaves.
        if (oct[i] == 2.f && scale[i] * 0.5f >= fp2[i]) {
            ++kept_some;
            const float two = (detail::value_noise(s[i], t[i], seed[i]) +
                               0.5f * detail::value_noise(2.f * s[i], 2.f * t[i], seed[i] + 0x9E3779B9u)) / 1.5f;
            CHECK(ref[i] == doctest::Approx(two).epsilon(1e-5));
        }
    }
    CHECK(kept_some > 10);
}
