// parallax/vision/sgm.hpp: semi-global stereo matching (Hirschmueller, "Stereo Processing by
// Semiglobal Matching and Mutual Information", TPAMI 2008).
//
// Input: rectified 8-bit grey left and right images (H, W). Output: (H, W) float disparity of the
// left view (left pixel x matches right pixel x - d), invalid_disparity where no match survives.
// Census 9x7 or Birchfield-Tomasi cost; 8, 4 or 3 ("3-way": left, right, top) aggregation paths with
// P1/P2; uniqueness, left-right consistency, parabola sub-pixel refinement, speckle filter.
//   parallax::vision::StereoSgm sgm({.num_disparities = 64});
//   auto disp = sgm.match(left_grey.view(), right_grey.view(), &pool);
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/vision/detail/sgm_kernels.hpp"
#include "parallax/vision/image.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <mutex>
#include <utility>
#include <vector>

namespace parallax::vision {

inline constexpr float invalid_disparity = -1.f;
inline bool valid_disparity(float d) noexcept { return d >= 0.f; }

enum class SgmCost { census, birchfield_tomasi };
enum class SgmPaths { eight, four, three_way };

struct SgmOptions {
    int min_disparity = 0;        // >= 0; the right view's disparities come from match_right
    int num_disparities = 64;     // disparities min_disparity ... min_disparity + num_disparities - 1
    SgmCost cost = SgmCost::census;
    int census_radius_x = 4, census_radius_y = 3;  // 9x7 window (62 bits)
    int block_size = 3;           // Birchfield-Tomasi costs are summed over block_size^2 (odd)
    SgmPaths paths = SgmPaths::eight;
    int p1 = 0, p2 = 0;           // 0: the defaults of the cost (census 7 / 100, BT 3 * bs^2 / 40 * bs^2)
    int uniqueness = 10;          // percent margin of the best cost over the others (beyond +-1); 0: off
    int lr_max_diff = 1;          // left-right consistency tolerance in pixels; < 0: off
    bool subpixel = true;
    int speckle_window = 50;      // regions of at most this many pixels are invalidated; 0: off
    float speckle_range = 1.f;    // neighbours within this disparity difference are one region
    bool reference_kernels = false;  // run the scalar reference loops (tests and benches compare)
    bool keep_volumes = false;    // 3-way keeps only the rows in flight; true: also fill matching_costs / aggregated_costs
};

// Invalidate connected regions (4-neighbours whose disparities differ by at most `range`) of at most
// `max_size` pixels, as OpenCV's filterSpeckles: small islands are usually mismatches.
struct SpeckleScratch {  // a caller's buffers save fresh pages per call (a region can span the image)
    std::vector<std::uint8_t> seen;                                // (H, W)
    std::vector<std::pair<std::uint32_t, std::uint32_t>> stack, region;  // (y, x) to visit; the first max_size + 1 of a region
};
inline void filter_speckles(ImageView<float> disp, int max_size, float range, SpeckleScratch* scratch = nullptr)
{
    if (max_size <= 0) return;
    const std::size_t w = disp.width, h = disp.height, limit = std::size_t(max_size);
    SpeckleScratch own;
    SpeckleScratch& sc = scratch ? *scratch : own;
    sc.seen.assign(w * h, 0);
    for (std::size_t y0 = 0; y0 < h; ++y0)
        for (std::size_t x0 = 0; x0 < w; ++x0) {
            if (sc.seen[y0 * w + x0] || !valid_disparity(disp(y0, x0))) continue;
            sc.stack.assign(1, {std::uint32_t(y0), std::uint32_t(x0)});
            sc.region.clear();
            sc.seen[y0 * w + x0] = 1;
            std::size_t size = 0;
            while (!sc.stack.empty()) {
                const auto [y, x] = sc.stack.back();
                sc.stack.pop_back();
                if (++size <= limit) sc.region.push_back({y, x});
                const float d = disp(y, x);
                auto visit = [&](std::uint32_t qy, std::uint32_t qx) {
                    std::uint8_t& seen = sc.seen[std::size_t(qy) * w + qx];
                    if (seen) return;
                    const float e = disp(qy, qx);
                    if (valid_disparity(e) && std::abs(e - d) <= range) {
                        seen = 1;
                        sc.stack.push_back({qy, qx});
                    }
                };
                if (x > 0) visit(y, x - 1);
                if (x + 1 < w) visit(y, x + 1);
                if (y > 0) visit(y - 1, x);
                if (y + 1 < h) visit(y + 1, x);
            }
            if (size <= limit)
                for (const auto& [y, x] : sc.region) disp(y, x) = invalid_disparity;
        }
}

class StereoSgm {
public:
    explicit StereoSgm(const SgmOptions& opt = {}) : opt_(opt)
    {
        PARALLAX_ASSERT(opt.min_disparity >= 0, "parallax::vision::StereoSgm: min_disparity must be >= 0 (use match_right for the right view)");
        PARALLAX_ASSERT(opt.num_disparities >= 1 && opt.num_disparities <= 1024, "parallax::vision::StereoSgm: num_disparities must be in 1..1024");
        PARALLAX_ASSERT(opt.cost != SgmCost::census || (2 * opt.census_radius_x + 1) * (2 * opt.census_radius_y + 1) - 1 <= 64,
                        "parallax::vision::StereoSgm: a census window holds at most 64 neighbours (9x7 or 7x9 at most)");
        PARALLAX_ASSERT(opt.block_size >= 1 && opt.block_size % 2 == 1, "parallax::vision::StereoSgm: block_size must be odd and positive");
        const bool census = opt.cost == SgmCost::census;
        const int area = opt.block_size * opt.block_size;
        p1_ = opt.p1 > 0 ? opt.p1 : (census ? 7 : 3 * area);
        p2_ = opt.p2 > 0 ? opt.p2 : (census ? 100 : 40 * area);
        PARALLAX_ASSERT(p1_ < p2_ && p2_ < 16384, "parallax::vision::StereoSgm: need 0 < P1 < P2 < 16384");
    }

    const SgmOptions& options() const noexcept { return opt_; }
    int p1() const noexcept { return p1_; }
    int p2() const noexcept { return p2_; }

    // Disparity of the left view. Columns x < min_disparity + num_disparities - 1, where some
    // candidate would fall outside the right image, are invalid.
    Image<float> match(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, ThreadPool* pool = nullptr)
    {
        Image<float> out;
        match(left, right, out, pool);
        return out;
    }
    void match(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, Image<float>& out, ThreadPool* pool = nullptr)
    {
        PARALLAX_ASSERT(left.channels == 1 && right.channels == 1, "parallax::vision::StereoSgm: images must be grey (convert with rgb_to_grey)");
        PARALLAX_ASSERT(left.width == right.width && left.height == right.height, "parallax::vision::StereoSgm: left and right must have the same size");
        PARALLAX_ASSERT(left.width > std::size_t(opt_.min_disparity + opt_.num_disparities) && left.height >= 1,
                        "parallax::vision::StereoSgm: the image must be wider than min_disparity + num_disparities");
        w_ = left.width;
        h_ = left.height;
        d_ = std::size_t(opt_.num_disparities);
        if (out.width() != w_ || out.height() != h_ || out.channels() != 1) out = Image<float>(w_, h_, 1);
        const bool three = opt_.paths == SgmPaths::three_way;
        if (!three || opt_.keep_volumes || opt_.cost == SgmCost::birchfield_tomasi) {
            cost_.resize(w_ * h_ * d_);
            sum_.resize(w_ * h_ * d_);
        }
        if (three) {
            if (opt_.reference_kernels) match_three_way<false>(left, right, out, pool);
            else match_three_way<true>(left, right, out, pool);
            filter_speckles(out.view(), opt_.speckle_window, opt_.speckle_range, &speckles_);
            return;
        }
        if (opt_.cost == SgmCost::census) census_cost(left, right, pool);
        else if (opt_.reference_kernels) bt_cost<false>(left, right, pool);
        else bt_cost<true>(left, right, pool);
        if (opt_.reference_kernels) {
            aggregate<false>(pool);
            select<false>(out, pool);
        } else {
            aggregate<true>(pool);
            select<true>(out, pool);
        }
        filter_speckles(out.view(), opt_.speckle_window, opt_.speckle_range, &speckles_);
    }

    // Disparity of the right view (right pixel x matches left pixel x + d), by matching the mirrored
    // pair: its invalid border is on the right, where the left view's is on the left.
    Image<float> match_right(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, ThreadPool* pool = nullptr)
    {
        Image<float> d;
        match_right(left, right, d, pool);
        return d;
    }
    void match_right(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, Image<float>& out, ThreadPool* pool = nullptr)
    {
        PARALLAX_ASSERT(left.channels == 1 && right.channels == 1 && left.width == right.width && left.height == right.height,
                        "parallax::vision::StereoSgm::match_right: images must be grey and of the same size");
        auto mirror = [](ImageView<const std::uint8_t> v, Image<std::uint8_t>& m) {
            if (m.width() != v.width || m.height() != v.height) m = Image<std::uint8_t>(v.width, v.height, 1);
            for (std::size_t y = 0; y < v.height; ++y)
                for (std::size_t x = 0; x < v.width; ++x) m(y, x) = v(y, v.width - 1 - x);
        };
        mirror(right, mirror_l_);
        mirror(left, mirror_r_);
        match(mirror_l_.view(), mirror_r_.view(), out, pool);
        for (std::size_t y = 0; y < out.height(); ++y) std::reverse(&out(y, 0), &out(y, 0) + out.width());
    }

    // The aggregated cost volume of the last match, (H, W, D) with D innermost (for tests and tools;
    // 3-way fills them only with keep_volumes).
    const std::vector<std::uint16_t>& aggregated_costs() const noexcept { return sum_; }
    const std::vector<std::uint16_t>& matching_costs() const noexcept { return cost_; }

private:
    std::uint16_t* cost_at(std::size_t y, std::size_t x) noexcept { return cost_.data() + (y * w_ + x) * d_; }
    std::uint16_t* sum_at(std::size_t y, std::size_t x) noexcept { return sum_.data() + (y * w_ + x) * d_; }

    void census_cost(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, ThreadPool* pool)
    {
        const int rx = opt_.census_radius_x, ry = opt_.census_radius_y;
        parallel_for(pool, h_, [&](std::size_t y0, std::size_t y1) {
            std::vector<std::uint8_t> padded;
            std::vector<std::uint64_t> cl(w_), cr(w_), rev;
            for (std::size_t y = y0; y < y1; ++y) {
                detail::census_row(left.data, w_, h_, left.stride, rx, ry, y, cl.data(), padded);
                detail::census_row(right.data, w_, h_, right.stride, rx, ry, y, cr.data(), padded);
                detail::census_cost_row(cl.data(), cr.data(), w_, std::size_t(opt_.min_disparity), d_, cost_at(y, 0), rev);
            }
        });
    }

    // BT costs summed over block_size^2 (borders replicate the per-pixel costs of the edge pixels) into
    // cost_, capped so that a path step never saturates: L <= cost + P2, and the step adds P1 to it.
    static constexpr std::uint16_t bt_cap = 0xFFFF - 2 * 16384;
    template <bool Simd>
    void bt_cost(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, ThreadPool* pool)
    {
        if constexpr (!Simd) {
            bt_cost_reference(left, right, pool);
        } else {
            // Row by row: per-pixel costs, their horizontal box sums (kept for the block_size rows a
            // vertical sum needs, each made once per chunk), then the vertical sum straight into cost_.
            const std::size_t dmin = std::size_t(opt_.min_disparity), row = w_ * d_, bs = std::size_t(opt_.block_size);
            const auto r = std::ptrdiff_t(bs / 2);
            parallel_for(pool, h_, [&](std::size_t y0, std::size_t y1) {
                detail::BtRowScratch sc;
                std::vector<std::uint16_t> pix(row), ring(bs * row);
                std::vector<std::size_t> tag(bs, h_);  // source row held by each ring slot; h_: none
                std::vector<const std::uint16_t*> hp(bs), vp(bs);
                // Rows y-r..y+r, clamped, are consecutive integers: no two share a slot (y mod bs).
                auto hsum = [&](std::size_t yy) -> const std::uint16_t* {
                    std::uint16_t* slot = ring.data() + (yy % bs) * row;
                    if (tag[yy % bs] == yy) return slot;
                    tag[yy % bs] = yy;
                    detail::bt_prepare_row(left.row(yy), right.row(yy), w_, dmin, d_, sc);
                    detail::bt_cost_row_simd(left.row(yy), w_, dmin, d_, pix.data(), sc);
                    for (std::size_t x = 0; x < w_; ++x) {
                        for (std::size_t k = 0; k < bs; ++k)
                            hp[k] = pix.data() + std::size_t(std::clamp<std::ptrdiff_t>(std::ptrdiff_t(x + k) - r, 0, std::ptrdiff_t(w_) - 1)) * d_;
                        detail::sum_rows_simd(hp.data(), bs, slot + x * d_, d_, 0xFFFF);
                    }
                    return slot;
                };
                for (std::size_t y = y0; y < y1; ++y) {
                    for (std::size_t k = 0; k < bs; ++k)
                        vp[k] = hsum(std::size_t(std::clamp<std::ptrdiff_t>(std::ptrdiff_t(y + k) - r, 0, std::ptrdiff_t(h_) - 1)));
                    detail::sum_rows_simd(vp.data(), bs, cost_at(y, 0), row, bt_cap);
                }
            });
        }
    }

    // The scalar reference: per-pixel costs of the whole image, then a direct box sum per entry.
    void bt_cost_reference(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, ThreadPool* pool)
    {
        // Per-pixel costs into sum_ (scratch), then the block_size^2 box sum into cost_.
        parallel_for(pool, h_, [&](std::size_t y0, std::size_t y1) {
            detail::BtRowScratch sc;
            for (std::size_t y = y0; y < y1; ++y)
                detail::bt_cost_row_scalar(left.row(y), right.row(y), w_, std::size_t(opt_.min_disparity), d_, sum_at(y, 0), sc);
        });
        const auto r = std::ptrdiff_t(opt_.block_size / 2);
        const std::size_t row = w_ * d_;
        parallel_for(pool, h_, [&](std::size_t y0, std::size_t y1) {
            std::vector<std::uint32_t> col(row);
            for (std::size_t y = y0; y < y1; ++y) {
                std::fill(col.begin(), col.end(), 0u);
                for (std::ptrdiff_t dy = -r; dy <= r; ++dy) {
                    const auto yy = std::size_t(std::clamp<std::ptrdiff_t>(std::ptrdiff_t(y) + dy, 0, std::ptrdiff_t(h_) - 1));
                    const std::uint16_t* src = sum_.data() + yy * row;
                    for (std::size_t i = 0; i < row; ++i) col[i] += src[i];
                }
                std::uint16_t* dst = cost_.data() + y * row;
                for (std::size_t x = 0; x < w_; ++x)
                    for (std::size_t d = 0; d < d_; ++d) {
                        std::uint32_t acc = 0;
                        for (std::ptrdiff_t dx = -r; dx <= r; ++dx) {
                            const auto xx = std::size_t(std::clamp<std::ptrdiff_t>(std::ptrdiff_t(x) + dx, 0, std::ptrdiff_t(w_) - 1));
                            acc += col[xx * d_ + d];
                        }
                        dst[x * d_ + d] = std::uint16_t(std::min<std::uint32_t>(acc, bt_cap));
                    }
            }
        });
    }

    // Left->right and right->left along every row: rows are independent. This pass writes the sums.
    template <bool Simd>
    void aggregate_rows(ThreadPool* pool)
    {
        const auto p1 = std::uint16_t(p1_), p2 = std::uint16_t(p2_);
        parallel_for(pool, h_, [&](std::size_t y0, std::size_t y1) {
            std::vector<std::uint16_t> buf(2 * (d_ + 2), detail::sgm_inf);
            std::uint16_t* a = buf.data() + 1;
            std::uint16_t* b = buf.data() + d_ + 3;
            for (std::size_t y = y0; y < y1; ++y) {
                std::uint16_t mn = detail::sgm_start<false>(cost_at(y, 0), a, sum_at(y, 0), d_);
                for (std::size_t x = 1; x < w_; ++x) {
                    mn = step<Simd, false>(a, mn, cost_at(y, x), b, sum_at(y, x), d_, p1, p2);
                    std::swap(a, b);
                }
                mn = detail::sgm_start<true>(cost_at(y, w_ - 1), a, sum_at(y, w_ - 1), d_);
                for (std::size_t x = w_ - 1; x-- > 0;) {
                    mn = step<Simd, true>(a, mn, cost_at(y, x), b, sum_at(y, x), d_, p1, p2);
                    std::swap(a, b);
                }
            }
        });
    }

    // One path direction with a vertical component: each pixel follows (y - dy, x - dx). The lines
    // x - dx*dy*y = k are independent, so bands of k run in parallel, each sweeping the rows in order
    // and touching a contiguous run of pixels per row.
    template <bool Simd>
    void aggregate_band(int dx, int dy, ThreadPool* pool)
    {
        const auto p1 = std::uint16_t(p1_), p2 = std::uint16_t(p2_);
        const std::ptrdiff_t s = dx * dy, w = std::ptrdiff_t(w_), h = std::ptrdiff_t(h_);
        const std::ptrdiff_t kmin = s > 0 ? -(h - 1) : 0, kmax = s < 0 ? w + h - 1 : w;  // [kmin, kmax)
        const std::size_t lines = std::size_t(kmax - kmin);
        const std::size_t chunks = std::min<std::size_t>(lines, pool ? pool->size() * 4 : 1);
        const std::size_t dp = d_ + 2;
        if (band_buf_.size() < chunks) band_buf_.resize(chunks), band_min_.resize(chunks);
        parallel_for(pool, chunks, [&](std::size_t c0, std::size_t c1) {
            for (std::size_t c = c0; c < c1; ++c) {
                const std::ptrdiff_t k0 = kmin + std::ptrdiff_t(c * lines / chunks), k1 = kmin + std::ptrdiff_t((c + 1) * lines / chunks);
                const auto n = std::size_t(k1 - k0);
                // Kept between calls: only the padding (d = -1, D) must hold infinity, and nothing
                // else writes there, so a buffer is filled once when it grows.
                std::vector<std::uint16_t>& buf = band_buf_[c];
                std::vector<std::uint16_t>& mins = band_min_[c];
                if (buf.size() < 2 * n * dp) buf.assign(2 * n * dp, detail::sgm_inf);
                if (mins.size() < 2 * n) mins.resize(2 * n);
                for (std::ptrdiff_t t = 0; t < h; ++t) {
                    const std::ptrdiff_t y = dy > 0 ? t : h - 1 - t;
                    const std::ptrdiff_t xlo = std::max<std::ptrdiff_t>(0, k0 + s * y), xhi = std::min<std::ptrdiff_t>(w, k1 + s * y);
                    std::uint16_t* cur = buf.data() + std::size_t(t & 1) * n * dp + 1;
                    std::uint16_t* prev = buf.data() + std::size_t((t + 1) & 1) * n * dp + 1;
                    std::uint16_t* mcur = mins.data() + std::size_t(t & 1) * n;
                    std::uint16_t* mprev = mins.data() + std::size_t((t + 1) & 1) * n;
                    for (std::ptrdiff_t x = xlo; x < xhi; ++x) {
                        const auto i = std::size_t(x - s * y - k0);
                        const std::ptrdiff_t px = x - dx;
                        const auto yy = std::size_t(y), xx = std::size_t(x);
                        if (t > 0 && px >= 0 && px < w)
                            mcur[i] = step<Simd, true>(prev + i * dp, mprev[i], cost_at(yy, xx), cur + i * dp, sum_at(yy, xx), d_, p1, p2);
                        else
                            mcur[i] = detail::sgm_start<true>(cost_at(yy, xx), cur + i * dp, sum_at(yy, xx), d_);
                    }
                }
            }
        });
    }

    template <bool Simd, bool Accumulate>
    static std::uint16_t step(const std::uint16_t* lp, std::uint16_t minp, const std::uint16_t* c, std::uint16_t* lc, std::uint16_t* s,
                              std::size_t d_count, std::uint16_t p1, std::uint16_t p2) noexcept
    {
        if constexpr (Simd) return detail::sgm_step<Accumulate>(lp, minp, c, lc, s, d_count, p1, p2);
        else return detail::sgm_step_scalar<Accumulate>(lp, minp, c, lc, s, d_count, p1, p2);
    }

    // Two raster sweeps (Hirschmueller's original schedule): the downward one carries left->right and
    // the paths from the row above (dx = -1, 0, 1), the upward one right->left and the paths from the
    // row below. Each pixel's costs are read once per sweep and its sum written once, instead of once
    // per path; the two sweeps run on two threads into two sum volumes, added at the end. Rows are
    // sequential, so this is for pools of one or two threads; wider pools use the line bands.
    template <bool Simd>
    void sweep(int dy, const std::vector<int>& dxs, std::uint16_t* sums, std::vector<std::uint16_t>& rows, std::vector<std::uint16_t>& mins)
    {
        const auto p1 = std::uint16_t(p1_), p2 = std::uint16_t(p2_);
        const std::size_t dp = d_ + 2, nv = dxs.size();
        // Kept between calls (only the d = -1 and d = D padding must be infinite, and nothing writes it).
        if (rows.size() != 2 * nv * w_ * dp) rows.assign(2 * nv * w_ * dp, detail::sgm_inf);
        if (mins.size() < 2 * nv * w_) mins.resize(2 * nv * w_);
        std::vector<std::uint16_t> hb(2 * dp, detail::sgm_inf);
        std::uint16_t* ha = hb.data() + 1;
        std::uint16_t* hc = hb.data() + dp + 1;
        for (std::size_t t = 0; t < h_; ++t) {
            const std::size_t y = dy > 0 ? t : h_ - 1 - t;
            const std::size_t cur = t & 1, prev = cur ^ 1;
            std::uint16_t hmin = 0;
            for (std::size_t i = 0; i < w_; ++i) {
                const std::size_t x = dy > 0 ? i : w_ - 1 - i;  // left->right going down, right->left going up
                const std::uint16_t* c = cost_at(y, x);
                std::uint16_t* s = sums + (y * w_ + x) * d_;
                if (i == 0) {
                    hmin = detail::sgm_start<false>(c, ha, s, d_);
                } else {
                    hmin = step<Simd, false>(ha, hmin, c, hc, s, d_, p1, p2);
                    std::swap(ha, hc);
                }
                for (std::size_t k = 0; k < nv; ++k) {
                    const std::ptrdiff_t px = std::ptrdiff_t(x) - dxs[k];
                    std::uint16_t* lc = rows.data() + ((cur * nv + k) * w_ + x) * dp + 1;
                    std::uint16_t& mc = mins[(cur * nv + k) * w_ + x];
                    if (t > 0 && px >= 0 && px < std::ptrdiff_t(w_)) {
                        const std::size_t q = (prev * nv + k) * w_ + std::size_t(px);
                        mc = step<Simd, true>(rows.data() + q * dp + 1, mins[q], c, lc, s, d_, p1, p2);
                    } else {
                        mc = detail::sgm_start<true>(c, lc, s, d_);
                    }
                }
            }
        }
    }

    template <bool Simd>
    void aggregate(ThreadPool* pool)
    {
        if (!pool || pool->size() <= 2) {
            const std::vector<int> down = opt_.paths == SgmPaths::eight ? std::vector<int>{-1, 0, 1} : std::vector<int>{0};
            const std::vector<int> up = down;  // 8 or 4 paths: 3-way runs match_three_way
            sum2_.resize(sum_.size());
            parallel_for(pool, 2, [&](std::size_t a, std::size_t b) {
                for (std::size_t j = a; j < b; ++j) {
                    if (j == 0) sweep<Simd>(1, down, sum_.data(), sweep_rows_[0], sweep_min_[0]);
                    else sweep<Simd>(-1, up, sum2_.data(), sweep_rows_[1], sweep_min_[1]);
                }
            });
            parallel_for(pool, h_, [&](std::size_t y0, std::size_t y1) {
                std::uint16_t* a = sum_.data() + y0 * w_ * d_;
                const std::uint16_t* b = sum2_.data() + y0 * w_ * d_;
                const std::size_t n = (y1 - y0) * w_ * d_;
                for (std::size_t i = 0; i < n; ++i) a[i] = detail::sat_add_u16(a[i], b[i]);
            });
            return;
        }
        aggregate_rows<Simd>(pool);
        aggregate_band<Simd>(0, 1, pool);
        aggregate_band<Simd>(0, -1, pool);
        if (opt_.paths == SgmPaths::four) return;
        aggregate_band<Simd>(1, 1, pool);
        aggregate_band<Simd>(-1, 1, pool);
        aggregate_band<Simd>(1, -1, pool);
        aggregate_band<Simd>(-1, -1, pool);
    }

    // Winner-takes-all with uniqueness, sub-pixel parabola, and the left-right check against the
    // right view's winners read off the same volume (right pixel xr, disparity d <-> left xr + d).
    template <bool Simd>
    void select(Image<float>& out, ThreadPool* pool)
    {
        parallel_for(pool, h_, [&](std::size_t y0, std::size_t y1) {
            std::vector<std::uint16_t> rev_cost(w_ + d_), rev_d(w_ + d_);
            for (std::size_t y = y0; y < y1; ++y) select_row<Simd>(sum_at(y, 0), &out(y, 0), rev_cost, rev_d);
        });
    }

    // One row of select: sums (W, D) to disparities o[0, W). rev_cost / rev_d (W + D) are scratch for
    // the right view's winners, indexed W-1-xr (reversed, so pixel x's candidates are contiguous).
    template <bool Simd>
    void select_row(const std::uint16_t* srow, float* o, std::vector<std::uint16_t>& rev_cost, std::vector<std::uint16_t>& rev_d) const
    {
        select_begin(rev_cost, rev_d);
        for (std::size_t x = 0; x < w_; ++x) select_pixel<Simd>(x, srow + x * d_, o, rev_cost, rev_d);
        select_end(o, rev_cost, rev_d);
    }
    void select_begin(std::vector<std::uint16_t>& rev_cost, std::vector<std::uint16_t>& rev_d) const
    {
        rev_cost.resize(w_ + d_), rev_d.resize(w_ + d_);
        std::fill(rev_cost.begin(), rev_cost.end(), detail::sgm_inf);
    }
    // Pixels in increasing x (ties in the right view keep the smaller x).
    template <bool Simd>
    void select_pixel(std::size_t x, const std::uint16_t* sp, float* o, std::vector<std::uint16_t>& rev_cost, std::vector<std::uint16_t>& rev_d) const
    {
        const int dmin = opt_.min_disparity;
        const std::size_t x_valid = std::size_t(dmin + opt_.num_disparities - 1);
        // Candidates d = 0..n-1 land on right pixels x - dmin - d >= 0.
        if (x >= std::size_t(dmin)) {
            const std::size_t n = std::min(d_, x - std::size_t(dmin) + 1), at = w_ - 1 - (x - std::size_t(dmin));
            if constexpr (Simd) detail::sgm_track_right_simd(sp, n, rev_cost.data() + at, rev_d.data() + at);
            else detail::sgm_track_right_scalar(sp, n, rev_cost.data() + at, rev_d.data() + at);
        }
        o[x] = invalid_disparity;
        if (x < x_valid) return;
        const auto win = Simd ? detail::sgm_winner_simd(sp, d_, opt_.uniqueness) : detail::sgm_winner_scalar(sp, d_, opt_.uniqueness);
        if (!win.unique) return;
        const std::size_t best = win.d;
        float disp = float(dmin) + float(best);
        if (opt_.subpixel && best > 0 && best + 1 < d_) {
            const int a = sp[best - 1], b = sp[best], c = sp[best + 1];
            const int denom = std::max(a + c - 2 * b, 1);
            disp += float(a - c) / float(2 * denom);
        }
        o[x] = disp;
    }
    // The left-right check, once the row's right-view winners are complete.
    void select_end(float* o, const std::vector<std::uint16_t>& rev_cost, const std::vector<std::uint16_t>& rev_d) const
    {
        if (opt_.lr_max_diff < 0) return;
        const int dmin = opt_.min_disparity;
        for (std::size_t x = std::size_t(dmin + opt_.num_disparities - 1); x < w_; ++x) {
            if (!valid_disparity(o[x])) continue;
            // A sub-pixel disparity lies between two right pixels: it is consistent when either
            // of them agrees (OpenCV rounds both ways too), so rounding cannot reject a match.
            const int lo = int(o[x]), hi = lo + (float(lo) < o[x]);
            auto disagrees = [&](int di) {
                const std::ptrdiff_t xr = std::ptrdiff_t(x) - di;
                if (xr < 0) return false;
                const std::size_t at = w_ - 1 - std::size_t(xr);
                return rev_cost[at] != detail::sgm_inf && std::abs(dmin + int(rev_d[at]) - di) > opt_.lr_max_diff;
            };
            if (disagrees(lo) && disagrees(hi)) o[x] = invalid_disparity;
        }
    }

    // 3-way (left->right, right->left, top->bottom) in one pass over the rows, as OpenCV's
    // MODE_SGBM_3WAY: no path looks up, so row y is final once row y - 1's vertical L is known, and
    // only a few rows of costs and sums exist at a time (they stay in cache instead of streaming three
    // H*W*D volumes through memory). Stage 1 of a row (its costs and both horizontal paths) depends on
    // nothing else; stage 2 (the vertical path and select) must take the rows in order. With a pool,
    // two threads share a ring of rows: either claims the next stage-1 row, and whichever holds the
    // stage-2 lock advances stage 2 over the rows that are ready. Every row is computed the same way
    // whoever runs it, so the result does not depend on the thread count or the schedule.
    struct ThreeWayScratch {  // one per thread running stage 1
        std::vector<std::uint8_t> padded;
        std::vector<std::uint64_t> cl, cr, rev;
        std::vector<std::uint16_t> hbuf;
    };
    template <bool Simd>
    void match_three_way(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, Image<float>& out, ThreadPool* pool)
    {
        const std::size_t row = w_ * d_, dp = d_ + 2;
        const bool census = opt_.cost == SgmCost::census;
        const bool keep = opt_.keep_volumes;
        if (!census) bt_cost<Simd>(left, right, pool);  // BT's box sum spans rows: its volume is made first
        const bool two = pool && pool->size() >= 2;
        // Rows in flight: one without a pool; with one, about 1 MiB of costs and sums, so a thread
        // that is descheduled for a while does not stall the other at once.
        const std::size_t ring = two ? std::clamp<std::size_t>((std::size_t(1) << 20) / (4 * row), 4, 32) : 1;
        tw_cost_.resize(census ? ring * row : 0);
        tw_sum_.resize(ring * row);
        if (tw_v_.size() != 2 * w_ * dp) tw_v_.assign(2 * w_ * dp, detail::sgm_inf);  // the d = -1, D padding stays infinite
        tw_vmin_.resize(w_);
        const auto p1 = std::uint16_t(p1_), p2 = std::uint16_t(p2_);
        const int rx = opt_.census_radius_x, ry = opt_.census_radius_y;

        auto cost_row = [&](std::size_t y) { return census ? tw_cost_.data() + (y % ring) * row : cost_at(y, 0); };
        auto produce = [&](std::size_t y, ThreeWayScratch& sc) {
            std::uint16_t* c = cost_row(y);
            std::uint16_t* s = tw_sum_.data() + (y % ring) * row;
            if (census) {
                sc.cl.resize(w_), sc.cr.resize(w_);
                detail::census_row(left.data, w_, h_, left.stride, rx, ry, y, sc.cl.data(), sc.padded);
                detail::census_row(right.data, w_, h_, right.stride, rx, ry, y, sc.cr.data(), sc.padded);
                detail::census_cost_row(sc.cl.data(), sc.cr.data(), w_, std::size_t(opt_.min_disparity), d_, c, sc.rev);
                if (keep) std::copy(c, c + row, cost_at(y, 0));
            }
            // Left->right and right->left in the same loop: each path is a chain of dependent steps
            // (L and its minimum feed the next pixel), so two chains give the core independent work.
            // Iteration i is pixel i of one and W-1-i of the other; whichever reaches a pixel first
            // writes its sum, the other adds (saturating adds of non-negative terms commute, so the
            // sums are those of two separate passes, bit for bit).
            if (sc.hbuf.size() != 4 * dp) sc.hbuf.assign(4 * dp, detail::sgm_inf);
            std::uint16_t* a = sc.hbuf.data() + 1;
            std::uint16_t* b = sc.hbuf.data() + dp + 1;
            std::uint16_t* e = sc.hbuf.data() + 2 * dp + 1;
            std::uint16_t* f = sc.hbuf.data() + 3 * dp + 1;
            const std::size_t last = w_ - 1;
            std::uint16_t mn = detail::sgm_start<false>(c, a, s, d_);
            std::uint16_t mr = last == 0 ? detail::sgm_start<true>(c, e, s, d_) : detail::sgm_start<false>(c + last * d_, e, s + last * d_, d_);
            for (std::size_t i = 1; i < w_; ++i) {
                const std::size_t xr = last - i;
                mn = 2 * i > last ? step<Simd, true>(a, mn, c + i * d_, b, s + i * d_, d_, p1, p2)
                                  : step<Simd, false>(a, mn, c + i * d_, b, s + i * d_, d_, p1, p2);
                mr = 2 * i >= last ? step<Simd, true>(e, mr, c + xr * d_, f, s + xr * d_, d_, p1, p2)
                                   : step<Simd, false>(e, mr, c + xr * d_, f, s + xr * d_, d_, p1, p2);
                std::swap(a, b), std::swap(e, f);
            }
        };
        auto consume = [&](std::size_t y) {
            const std::uint16_t* c = cost_row(y);
            std::uint16_t* s = tw_sum_.data() + (y % ring) * row;
            // Two rows of vertical L by parity: the step reads L(q, d +- 1) after writing L(p, d - 1).
            std::uint16_t* lv = tw_v_.data() + (y & 1) * w_ * dp + 1;
            const std::uint16_t* lq = tw_v_.data() + ((y + 1) & 1) * w_ * dp + 1;
            // Each pixel is selected right after its last path, while its sums are in L1.
            float* o = &out(y, 0);
            select_begin(tw_rev_cost_, tw_rev_d_);
            for (std::size_t x = 0; x < w_; ++x) {
                if (y == 0) tw_vmin_[x] = detail::sgm_start<true>(c + x * d_, lv + x * dp, s + x * d_, d_);
                else tw_vmin_[x] = step<Simd, true>(lq + x * dp, tw_vmin_[x], c + x * d_, lv + x * dp, s + x * d_, d_, p1, p2);
                select_pixel<Simd>(x, s + x * d_, o, tw_rev_cost_, tw_rev_d_);
            }
            select_end(o, tw_rev_cost_, tw_rev_d_);
            if (keep) std::copy(s, s + row, sum_at(y, 0));
        };

        if (!two) {
            for (std::size_t y = 0; y < h_; ++y) produce(y, tw_scratch_[0]), consume(y);
            return;
        }
        // claimed: rows given to stage 1; ready[slot] = y + 1 once row y's stage 1 is done; consumed:
        // rows through stage 2. Every change bumps `progress`, which an idle thread waits on, so no
        // wake-up is lost. Neither thread ever waits for the other to start: one alone does all rows
        // (the pool may run both chunks on one thread).
        std::atomic<std::size_t> claimed{0}, consumed{0};
        std::atomic<std::uint32_t> progress{0};
        std::vector<std::atomic<std::size_t>> ready(ring);
        for (auto& r : ready) r.store(0, std::memory_order_relaxed);
        std::mutex stage2;
        auto bump = [&] {
            progress.fetch_add(1, std::memory_order_release);
            progress.notify_all();
        };
        parallel_for(pool, 2, [&](std::size_t j0, std::size_t j1) {
            for (std::size_t j = j0; j < j1; ++j) {
                for (;;) {
                    const std::uint32_t seen = progress.load(std::memory_order_acquire);
                    bool did = false;
                    if (stage2.try_lock()) {
                        for (;;) {
                            const std::size_t c = consumed.load(std::memory_order_relaxed);
                            if (c == h_ || ready[c % ring].load(std::memory_order_acquire) != c + 1) break;
                            consume(c);
                            consumed.store(c + 1, std::memory_order_release);
                            bump();
                            did = true;
                        }
                        stage2.unlock();
                    }
                    const std::size_t c = consumed.load(std::memory_order_acquire);
                    if (c == h_) break;
                    std::size_t y = claimed.load(std::memory_order_relaxed);
                    if (y < h_ && y < c + ring) {
                        if (claimed.compare_exchange_strong(y, y + 1, std::memory_order_acq_rel)) {
                            produce(y, tw_scratch_[j]);
                            ready[y % ring].store(y + 1, std::memory_order_release);
                            bump();
                        }
                        continue;
                    }
                    if (!did) progress.wait(seen, std::memory_order_acquire);
                }
            }
        });
    }

    SgmOptions opt_;
    int p1_ = 0, p2_ = 0;
    std::size_t w_ = 0, h_ = 0, d_ = 0;
    std::vector<std::uint16_t> cost_;  // (H, W, D) matching costs
    std::vector<std::uint16_t> sum_;   // (H, W, D) costs summed over the paths
    std::vector<std::uint16_t> sum2_;  // (H, W, D) the upward sweep's share (two-sweep schedule)
    std::vector<std::vector<std::uint16_t>> band_buf_, band_min_;  // per line band: L of the previous row
    std::vector<std::uint16_t> sweep_rows_[2], sweep_min_[2];       // per sweep: L of the previous row, per path
    std::vector<std::uint16_t> tw_cost_, tw_sum_;  // 3-way: (ring, W, D) costs and sums of the rows in flight
    std::vector<std::uint16_t> tw_v_, tw_vmin_;    // 3-way: (2, W, D + 2) vertical L of the last two rows, (W) minima of the last
    std::vector<std::uint16_t> tw_rev_cost_, tw_rev_d_;  // 3-way: (W + D) select's right-view winners
    ThreeWayScratch tw_scratch_[2];                // 3-way: stage-1 scratch of each thread
    SpeckleScratch speckles_;                          // speckle filter regions
    Image<std::uint8_t> mirror_l_, mirror_r_;          // match_right's mirrored pair
};

}  // namespace parallax::vision
