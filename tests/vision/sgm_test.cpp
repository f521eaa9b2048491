#include "parallax/vision/sgm.hpp"

#include "parallax/vision/disparity_metrics.hpp"
#include "parallax/vision/synthetic_stereo.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <vector>

using namespace parallax;
using namespace parallax::vision;

TEST_CASE("sgm: the vector path step equals the scalar reference")
{
    Rng rng(5);
    for (std::size_t d_count : {64u, 37u, 8u}) {
        std::vector<std::uint16_t> lp(d_count + 2, vision::detail::sgm_inf), c(d_count), l1(d_count + 2), l2(d_count + 2), s1(d_count), s2(d_count);
        for (std::size_t d = 0; d < d_count; ++d) lp[d + 1] = std::uint16_t(rng.below(300)), c[d] = std::uint16_t(rng.below(64)), s1[d] = s2[d] = std::uint16_t(rng.below(1000));
        const std::uint16_t minp = *std::min_element(lp.begin() + 1, lp.end() - 1);
        const auto a = vision::detail::sgm_step_simd<true>(lp.data() + 1, minp, c.data(), l1.data() + 1, s1.data(), d_count, 7, 100);
        const auto b = vision::detail::sgm_step_scalar<true>(lp.data() + 1, minp, c.data(), l2.data() + 1, s2.data(), d_count, 7, 100);
        CHECK(a == b);
        CHECK(l1 == l2);
        CHECK(s1 == s2);
    }
}

TEST_CASE("sgm: the vector winner search equals the scalar reference")
{
    Rng rng(6);
    std::size_t not_unique = 0;
    for (std::size_t d_count : {64u, 37u, 100u, 8u})
        for (int uniqueness : {0, 10, 50})
            for (int trial = 0; trial < 200; ++trial) {
                // Few distinct values: ties and near-ties at any position, the tail past the last register included.
                std::vector<std::uint16_t> sp(d_count);
                const std::uint16_t base = trial % 3 == 0 ? std::uint16_t(60000) : std::uint16_t(rng.below(500));
                for (auto& v : sp) v = std::uint16_t(base + rng.below(trial % 2 ? 8 : 200));
                const auto a = vision::detail::sgm_winner_simd(sp.data(), d_count, uniqueness);
                const auto b = vision::detail::sgm_winner_scalar(sp.data(), d_count, uniqueness);
                CHECK(a.d == b.d);
                CHECK(a.cost == b.cost);
                CHECK(a.unique == b.unique);
                not_unique += !b.unique;
            }
    CHECK(not_unique > 100);  // both outcomes were exercised
}

namespace {
// Naive SGM aggregation: each of the 8 paths as its own recursion, summed (Hirschmueller eq. 13-14).
std::vector<int> naive_aggregate(const std::vector<std::uint16_t>& cost, int w, int h, int nd, int p1, int p2, int paths = 8)
{
    std::vector<int> sum(cost.size(), 0);
    const int dirs[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, 1}, {1, -1}, {-1, -1}};
    for (int di = 0; di < paths; ++di) {
        const auto& dir = dirs[di];
        const int dx = dir[0], dy = dir[1];
        std::vector<int> l(cost.size(), 0);
        auto at = [&](int y, int x, int d) { return (std::size_t(y) * std::size_t(w) + std::size_t(x)) * std::size_t(nd) + std::size_t(d); };
        // Visit pixels so that (y - dy, x - dx) comes first.
        for (int yi = 0; yi < h; ++yi)
            for (int xi = 0; xi < w; ++xi) {
                const int y = dy >= 0 ? yi : h - 1 - yi, x = dx >= 0 ? xi : w - 1 - xi;
                const int py = y - dy, px = x - dx;
                const bool has_prev = py >= 0 && py < h && px >= 0 && px < w;
                int minp = 1 << 30;
                if (has_prev)
                    for (int d = 0; d < nd; ++d) minp = std::min(minp, l[at(py, px, d)]);
                for (int d = 0; d < nd; ++d) {
                    int v = cost[at(y, x, d)];
                    if (has_prev) {
                        int m = std::min(l[at(py, px, d)], minp + p2);
                        if (d > 0) m = std::min(m, l[at(py, px, d - 1)] + p1);
                        if (d + 1 < nd) m = std::min(m, l[at(py, px, d + 1)] + p1);
                        v += m - minp;
                    }
                    l[at(y, x, d)] = v;
                    sum[at(y, x, d)] += v;
                }
            }
    }
    return sum;
}
}  // namespace

TEST_CASE("sgm: aggregation over 8 paths equals a naive recursion per path")
{
    Rng rng(11);
    auto pair = make_synthetic_stereo(37, 23, 12.f, rng);
    ThreadPool pool2(2), pool3(3);
    // No pool and two threads run the two raster sweeps; three threads the line bands.
    for (ThreadPool* pool : {static_cast<ThreadPool*>(nullptr), &pool2, &pool3})
    for (bool reference : {false, true}) {
        SgmOptions o;
        o.num_disparities = 16;
        o.reference_kernels = reference;
        StereoSgm sgm(o);
        sgm.match(pair.left.view(), pair.right.view(), pool);
        sgm.match(pair.left.view(), pair.right.view(), pool);  // reused scratch gives the same sums
        const auto want = naive_aggregate(sgm.matching_costs(), 37, 23, 16, sgm.p1(), sgm.p2());
        const auto& got = sgm.aggregated_costs();
        REQUIRE(got.size() == want.size());
        std::size_t mismatches = 0;
        for (std::size_t i = 0; i < got.size(); ++i) mismatches += int(got[i]) != want[i];
        CHECK(mismatches == 0);
    }
    // 3-way runs one pass over the rows (a two-stage pipeline with a pool) and keeps its volumes on request.
    for (auto [paths, n] : {std::pair{SgmPaths::four, 4}, std::pair{SgmPaths::three_way, 3}})
        for (ThreadPool* pool : {static_cast<ThreadPool*>(nullptr), &pool2, &pool3}) {
            SgmOptions o;
            o.num_disparities = 16;
            o.paths = paths;
            o.keep_volumes = true;
            StereoSgm sgm(o);
            sgm.match(pair.left.view(), pair.right.view(), pool);
            const auto want = naive_aggregate(sgm.matching_costs(), 37, 23, 16, sgm.p1(), sgm.p2(), n);
            std::size_t mismatches = 0;
            for (std::size_t i = 0; i < want.size(); ++i) mismatches += int(sgm.aggregated_costs()[i]) != want[i];
            CHECK(mismatches == 0);
        }
}

TEST_CASE("sgm: census cost is the Hamming distance of 9x7 census codes")
{
    Image<std::uint8_t> l(20, 9, 1), r(20, 9, 1);
    Rng rng(2);
    for (auto& v : l.pixels()) v = std::uint8_t(rng.below(256));
    for (auto& v : r.pixels()) v = std::uint8_t(rng.below(256));
    SgmOptions o;
    o.num_disparities = 4;
    StereoSgm sgm(o);
    sgm.match(l.view(), r.view());
    auto census = [](const Image<std::uint8_t>& im, int y, int x) {
        std::uint64_t c = 0;
        for (int dy = -3; dy <= 3; ++dy)
            for (int dx = -4; dx <= 4; ++dx) {
                if (!dx && !dy) continue;
                const int yy = std::clamp(y + dy, 0, 8), xx = std::clamp(x + dx, 0, 19);
                c = (c << 1) | std::uint64_t(im(std::size_t(yy), std::size_t(xx)) < im(std::size_t(y), std::size_t(x)));
            }
        return c;
    };
    const int y = 4, x = 10;
    for (int d = 0; d < 4; ++d)
        CHECK(sgm.matching_costs()[(std::size_t(y) * 20 + std::size_t(x)) * 4 + std::size_t(d)] == std::popcount(census(l, y, x) ^ census(r, y, x - d)));
}

namespace {
// Birchfield-Tomasi from its definition (Birchfield & Tomasi 1998, eq. 1-3, symmetric form), summed
// over the block with replicated borders, for left (y, x) against right (y, max(x - dmin - d, 0)).
std::vector<int> naive_bt_volume(const Image<std::uint8_t>& l, const Image<std::uint8_t>& r, int dmin, int nd, int bs)
{
    const int w = int(l.width()), h = int(l.height()), rad = bs / 2;
    auto px = [&](const Image<std::uint8_t>& im, int y, int x) { return int(im(std::size_t(y), std::size_t(std::clamp(x, 0, w - 1)))); };
    // Interval spanned by the linear interpolant within half a pixel of x (the row's ends add nothing).
    auto range = [&](const Image<std::uint8_t>& im, int y, int x) {
        const int v = px(im, y, x), a = x > 0 ? (v + px(im, y, x - 1)) / 2 : v, b = x + 1 < w ? (v + px(im, y, x + 1)) / 2 : v;
        return std::pair{std::min({v, a, b}), std::max({v, a, b})};
    };
    auto pixel = [&](int y, int x, int d) {
        const int xr = std::max(x - dmin - d, 0);
        const auto [llo, lhi] = range(l, y, x);
        const auto [rlo, rhi] = range(r, y, xr);
        const int il = px(l, y, x), ir = px(r, y, xr);
        return std::min(std::max({0, il - rhi, rlo - il}), std::max({0, ir - lhi, llo - ir}));
    };
    std::vector<int> out(std::size_t(w * h * nd));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int d = 0; d < nd; ++d) {
                int acc = 0;
                for (int dy = -rad; dy <= rad; ++dy)
                    for (int dx = -rad; dx <= rad; ++dx) acc += pixel(std::clamp(y + dy, 0, h - 1), std::clamp(x + dx, 0, w - 1), d);
                out[std::size_t((y * w + x) * nd + d)] = std::min(acc, 0xFFFF - 2 * 16384);
            }
    return out;
}
}  // namespace

TEST_CASE("sgm: the vector Birchfield-Tomasi cost volume equals its definition")
{
    Rng rng(12);
    ThreadPool pool2(2), pool3(3);
    struct Case {
        std::size_t w, h;
        int dmin, nd, bs;
    };
    // Odd disparity counts leave a scalar tail after the last register; a block taller than the image
    // clamps both ways; 2 grey levels (small costs, many ties) under bs 9; black and white under bs 7;
    // under bs 13, sums past the cap.
    for (const Case c : {Case{41, 9, 0, 16, 3}, Case{53, 6, 3, 37, 5}, Case{23, 2, 0, 7, 3}, Case{70, 5, 1, 40, 1}, Case{29, 11, 2, 9, 9},
                         Case{33, 8, 0, 24, 7}, Case{40, 16, 0, 8, 13}})
        for (ThreadPool* pool : {static_cast<ThreadPool*>(nullptr), &pool2, &pool3}) {
            Image<std::uint8_t> l(c.w, c.h, 1), r(c.w, c.h, 1);
            const int levels = c.bs == 9 ? 2 : 256;
            for (auto* im : {&l, &r})
                for (auto& v : im->pixels()) v = std::uint8_t(c.bs == 7 ? 255 * rng.below(2) : rng.below(std::uint64_t(levels)));
            if (c.bs == 13)  // a dark left view against a bright right one: costs near 255, sums near 169 * 255
                for (std::size_t i = 0; i < l.size(); ++i) l.data()[i] = std::uint8_t(rng.below(2)), r.data()[i] = std::uint8_t(255 - rng.below(2));
            for (bool reference : {false, true}) {
                SgmOptions o;
                o.cost = SgmCost::birchfield_tomasi;
                o.min_disparity = c.dmin, o.num_disparities = c.nd, o.block_size = c.bs;
                o.p1 = 1, o.p2 = 2;  // any valid pair: only the costs are compared
                o.reference_kernels = reference;
                StereoSgm sgm(o);
                sgm.match(l.view(), r.view(), pool);
                const auto want = naive_bt_volume(l, r, c.dmin, c.nd, c.bs);
                const auto& got = sgm.matching_costs();
                REQUIRE(got.size() == want.size());
                std::size_t mismatches = 0;
                for (std::size_t i = 0; i < got.size(); ++i) mismatches += int(got[i]) != want[i];
                INFO("w " << c.w << " h " << c.h << " dmin " << c.dmin << " nd " << c.nd << " bs " << c.bs << " reference " << reference);
                CHECK(mismatches == 0);
                if (c.bs == 13) CHECK(std::count(want.begin(), want.end(), 0xFFFF - 2 * 16384) > 0);  // the cap was reached
            }
        }
}

TEST_CASE("sgm: accuracy on a synthetic textured pair, identical with any thread count")
{
    Rng rng(3);
    const auto pair = make_synthetic_stereo(160, 96, 28.f, rng);
    SgmOptions o;
    o.num_disparities = 32;
    StereoSgm sgm(o);
    const auto d1 = sgm.match(pair.left.view(), pair.right.view());
    ThreadPool pool(3), pool2(2);
    const auto d3 = sgm.match(pair.left.view(), pair.right.view(), &pool);
    CHECK(d1.pixels() == d3.pixels());
    CHECK(sgm.match(pair.left.view(), pair.right.view(), &pool2).pixels() == d1.pixels());
    o.reference_kernels = true;
    StereoSgm ref(o);
    CHECK(ref.match(pair.left.view(), pair.right.view()).pixels() == d1.pixels());

    const auto r = bad_pixel_rates(pair.disparity.view(), d1.view(), 32);
    INFO("bad1 " << r.bad1 << " bad3 " << r.bad3 << " density " << r.density);
    CHECK(r.bad3 < 0.08);  // unmatched pixels count as bad: mostly the 5 % left invalid
    CHECK(r.density > 0.9);
    for (std::size_t y = 0; y < 96; ++y)
        for (std::size_t x = 0; x < 31; ++x) CHECK_FALSE(valid_disparity(d1(y, x)));  // candidates off the right image

    for (auto cost : {SgmCost::census, SgmCost::birchfield_tomasi})
        for (auto paths : {SgmPaths::four, SgmPaths::three_way}) {
            SgmOptions v;
            v.num_disparities = 32, v.cost = cost, v.paths = paths;
            StereoSgm m(v);
            const auto e1 = m.match(pair.left.view(), pair.right.view());
            const auto e = bad_pixel_rates(pair.disparity.view(), e1.view(), 32);
            CHECK(e.bad3 < 0.1);
            // 3-way's pipeline and 4 paths' sweeps: the same bits with any pool, and as the scalar loops.
            CHECK(m.match(pair.left.view(), pair.right.view(), &pool2).pixels() == e1.pixels());
            CHECK(m.match(pair.left.view(), pair.right.view(), &pool).pixels() == e1.pixels());
            v.reference_kernels = true;
            CHECK(StereoSgm(v).match(pair.left.view(), pair.right.view(), &pool2).pixels() == e1.pixels());
        }
}

TEST_CASE("sgm: the right view's disparities agree with the left view's")
{
    Rng rng(4);
    const auto pair = make_synthetic_stereo(128, 64, 20.f, rng);
    SgmOptions o;
    o.num_disparities = 24;
    StereoSgm sgm(o);
    const auto dl = sgm.match(pair.left.view(), pair.right.view());
    const auto dr = sgm.match_right(pair.left.view(), pair.right.view());
    std::size_t agree = 0, both = 0;
    for (std::size_t y = 0; y < 64; ++y)
        for (std::size_t x = 0; x < 128; ++x) {
            if (!valid_disparity(dl(y, x))) continue;
            const long xr = long(x) - std::lround(dl(y, x));
            if (xr < 0 || !valid_disparity(dr(y, std::size_t(xr)))) continue;
            ++both;
            agree += std::abs(dr(y, std::size_t(xr)) - dl(y, x)) <= 1.f;
        }
    CHECK(both > 4000);
    CHECK(double(agree) / double(both) > 0.97);
    for (std::size_t y = 0; y < 64; ++y) CHECK_FALSE(valid_disparity(dr(y, 127)));  // its border is on the right
}

TEST_CASE("sgm: speckle filter removes small islands only")
{
    Image<float> d(8, 4, 1, 5.f);
    d(1, 1) = 20.f;  // a 2-pixel island
    d(1, 2) = 20.5f;
    d(3, 7) = invalid_disparity;
    filter_speckles(d.view(), 2, 1.f);
    CHECK(d(1, 1) == invalid_disparity);
    CHECK(d(1, 2) == invalid_disparity);
    CHECK(d(0, 0) == 5.f);  // the big region stays
    CHECK(d(3, 7) == invalid_disparity);
    Image<float> e(8, 4, 1, 5.f);
    e(1, 1) = 20.f, e(1, 2) = 20.5f, e(2, 1) = 21.f;
    filter_speckles(e.view(), 2, 1.f);
    CHECK(e(1, 1) == 20.f);  // 3 pixels: larger than the window
}

TEST_CASE("sgm: misuse is refused")
{
    SgmOptions o;
    o.min_disparity = -4;
    CHECK_THROWS_AS(StereoSgm{o}, parallax::Error);
    Image<std::uint8_t> a(32, 8, 1), b(32, 8, 3);
    StereoSgm sgm;  // 64 disparities
    CHECK_THROWS_AS(sgm.match(a.view(), a.view()), parallax::Error);  // narrower than the range
    CHECK_THROWS_AS(sgm.match(a.view(), b.view()), parallax::Error);  // RGB
}
