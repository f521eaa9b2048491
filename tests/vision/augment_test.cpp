#include "parallax/vision/augment.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>

using namespace parallax;

TEST_CASE("augment: colour jitter matches torchvision 0.15's tensor ColorJitter (golden)")
{
    std::ifstream in(PARALLAX_TEST_DATA_DIR "/vision_augment_golden.json");
    REQUIRE(in.good());
    const auto j = nlohmann::json::parse(in);
    const std::size_t h = j.at("height"), w = j.at("width");
    const auto image = j.at("image_hwc").get<std::vector<float>>();
    REQUIRE(image.size() == h * w * 3);
    for (const auto& c : j.at("cases")) {
        vision::ColorJitterParams p;
        const auto order = c.at("order").get<std::vector<int>>();
        for (int k = 0; k < 4; ++k) p.order[std::size_t(k)] = std::uint8_t(order[std::size_t(k)]);
        p.brightness = c.at("brightness"), p.contrast = c.at("contrast"), p.saturation = c.at("saturation"), p.hue = c.at("hue");
        std::vector<float> x = image;
        vision::color_jitter(x.data(), h * w, p);
        const auto want = c.at("expected_hwc").get<std::vector<float>>();
        double err = 0;
        for (std::size_t i = 0; i < x.size(); ++i) err = std::max(err, double(std::abs(x[i] - want[i])));
        CAPTURE(c.at("order").dump());
        CHECK(err < 2e-6);
    }
}

TEST_CASE("augment: flip_swap mirrors both images and swaps them")
{
    using S = Shape<3, 5, 3>;
    Tensor<S> l(2), r(2);
    for (std::size_t i = 0; i < l.size(); ++i) l[i] = float(i), r[i] = float(1000 + i);
    const Tensor<S> l0 = l, r0 = r;
    vision::flip_swap(l, r, 1);
    for (std::size_t y = 0; y < 3; ++y)
        for (std::size_t x = 0; x < 5; ++x)
            for (std::size_t c = 0; c < 3; ++c) {
                CHECK(l(1, y, x, c) == r0(1, y, 4 - x, c));
                CHECK(r(1, y, x, c) == l0(1, y, 4 - x, c));
                CHECK(l(0, y, x, c) == l0(0, y, x, c));  // other samples untouched
            }
    vision::flip_swap(l, r, 1);  // an involution
    for (std::size_t i = 0; i < l.size(); ++i) CHECK(l[i] == l0[i]);
}

TEST_CASE("augment: sampled jitter lies in its ranges and the order is a permutation")
{
    vision::ColorJitterOptions o;
    Rng rng(3);
    for (int k = 0; k < 200; ++k) {
        const auto p = vision::sample_color_jitter(o, rng);
        auto ord = p.order;
        std::sort(ord.begin(), ord.end());
        CHECK(ord == std::array<std::uint8_t, 4>{0, 1, 2, 3});
        CHECK((p.brightness >= 0.8f && p.brightness <= 1.2f));
        CHECK((p.contrast >= 0.8f && p.contrast <= 1.2f));
        CHECK((p.saturation >= 0.8f && p.saturation <= 1.2f));
        CHECK((p.hue >= -0.1f && p.hue <= 0.1f));
    }
    o.hue = {-0.7, 0.1};
    CHECK_THROWS_AS(vision::sample_color_jitter(o, rng), parallax::Error);
}

TEST_CASE("augment: StereoAugment draws per pair by default, per image as an option, with the given probabilities")
{
    using S = Shape<4, 4, 3>;
    Tensor<S> l(1), r(1);
    Rng fill(5);
    vision::StereoAugment aug;
    int flips = 0, jitters = 0;
    for (std::uint64_t k = 0; k < 2000; ++k) {
        fill_uniform(l, fill, 0.f, 1.f);
        fill_uniform(r, fill, 0.f, 1.f);
        const auto d = aug(l, r, 0, Rng(11).split(k));
        flips += d.flipped, jitters += d.jittered;
        if (d.jittered) {
            CHECK(d.left.order == d.right.order);
            CHECK(d.left.brightness == d.right.brightness);
            CHECK(d.left.hue == d.right.hue);
        }
    }
    CHECK(std::abs(flips - 1000) < 120);  // binomial(2000, 0.5): sd 22
    CHECK(std::abs(jitters - 1000) < 120);

    aug.per_image = true;
    aug.jitter = 1.0;
    aug.flip = 0.0;
    const auto d = aug(l, r, 0, Rng(12));
    CHECK(d.jittered);
    CHECK(!d.flipped);
    CHECK(d.left.brightness != d.right.brightness);

    // Same rng, same result; the pair is jittered exactly as color_jitter with the drawn parameters.
    Tensor<S> l1 = l, r1 = r, l2 = l, r2 = r;
    aug.per_image = false;
    const auto d1 = aug(l1, r1, 0, Rng(13));
    aug(l2, r2, 0, Rng(13));
    for (std::size_t i = 0; i < l.size(); ++i) CHECK((l1[i] == l2[i] && r1[i] == r2[i]));
    Tensor<S> l3 = l;
    vision::color_jitter(l3, 0, d1.left);
    for (std::size_t i = 0; i < l.size(); ++i) CHECK(l3[i] == l1[i]);

    aug.jitter = 0.0;  // p = 0: nothing changes
    Tensor<S> l4 = l;
    aug(l4, r, 0, Rng(14));
    for (std::size_t i = 0; i < l.size(); ++i) CHECK(l4[i] == l[i]);
}

TEST_CASE("augment: data grafting takes rows [g, H) from the donor pair and optionally rolls them to the top")
{
    using S = Shape<10, 3, 2>;
    constexpr std::size_t H = 10, W = 3, C = 2, n = 4;
    Tensor<S> l0(n), r0(n);
    for (std::size_t i = 0; i < l0.size(); ++i) l0[i] = float(i), r0[i] = float(100000 + i);
    vision::DataGraft graft{.enabled = true};
    std::set<std::size_t> rows_seen, offsets_seen;
    int rolled = 0, trials = 400;
    for (int t = 0; t < trials; ++t) {
        Tensor<S> l = l0, r = r0;
        const auto d = graft(l, r, Rng(11).split(std::uint64_t(t)));
        rows_seen.insert(d.rows);
        offsets_seen.insert(d.offset);
        rolled += d.rolled;
        REQUIRE((d.offset >= 1 && d.offset < n));
        for (std::size_t i = 0; i < n; ++i)
            for (std::size_t y = 0; y < H; ++y) {
                // Naive statement of the rule: output row y shows source row y' of pair i or of its donor.
                const std::size_t src_y = d.rows == 0 ? y : d.rolled ? (y + d.rows) % H : y;
                const std::size_t src_i = d.rows == 0 || src_y < d.rows ? i : (i + d.offset) % n;
                for (std::size_t x = 0; x < W; ++x)
                    for (std::size_t c = 0; c < C; ++c) {
                        CHECK(l(i, y, x, c) == l0(src_i, src_y, x, c));
                        CHECK(r(i, y, x, c) == r0(src_i, src_y, x, c));
                    }
            }
    }
    CHECK(rows_seen == std::set<std::size_t>{0, 2, 4, 6, 8});  // g = k H / 5, k in {0, ..., 4}
    CHECK(offsets_seen == std::set<std::size_t>{1, 2, 3});
    CHECK(rolled > trials / 2 - 60);
    CHECK(rolled < trials / 2 + 60);

    Tensor<S> l1(1), r1(1);  // one pair has no donor
    for (std::size_t i = 0; i < l1.size(); ++i) l1[i] = float(i), r1[i] = float(-i);
    const Tensor<S> l1c = l1;
    for (int t = 0; t < 20; ++t) graft(l1, r1, Rng(5).split(std::uint64_t(t)));
    for (std::size_t i = 0; i < l1.size(); ++i) CHECK(l1[i] == l1c[i]);
}
