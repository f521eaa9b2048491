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
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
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
};

// Invalidate connected regions (4-neighbours whose disparities differ by at most `range`) of at most
// `max_size` pixels, as OpenCV's filterSpeckles: small islands are usually mismatches.
inline void filter_speckles(ImageView<float> disp, int max_size, float range, std::vector<std::int32_t>* scratch = nullptr)
{
    if (max_size <= 0) return;
    const std::size_t w = disp.width, h = disp.height;
    std::vector<std::int32_t> own;
    std::vector<std::int32_t>& label = scratch ? *scratch : own;  // a caller's buffer saves 4 bytes/pixel of fresh pages per call
    label.assign(w * h, -1);
    std::vector<std::size_t> stack, region;
    std::int32_t next = 0;
    for (std::size_t start = 0; start < w * h; ++start) {
        if (label[start] >= 0 || !valid_disparity(disp(start / w, start % w))) continue;
        stack.assign(1, start);
        region.clear();
        label[start] = next;
        while (!stack.empty()) {
            const std::size_t p = stack.back();
            stack.pop_back();
            region.push_back(p);
            const std::size_t y = p / w, x = p % w;
            const float d = disp(y, x);
            auto visit = [&](std::size_t q) {
                if (label[q] >= 0) return;
                const float e = disp(q / w, q % w);
                if (valid_disparity(e) && std::abs(e - d) <= range) {
                    label[q] = next;
                    stack.push_back(q);
                }
            };
            if (x > 0) visit(p - 1);
            if (x + 1 < w) visit(p + 1);
            if (y > 0) visit(p - w);
            if (y + 1 < h) visit(p + w);
        }
        if (region.size() <= std::size_t(max_size))
            for (std::size_t p : region) disp(p / w, p % w) = invalid_disparity;
        ++next;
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
        cost_.resize(w_ * h_ * d_);
        sum_.resize(w_ * h_ * d_);
        if (opt_.cost == SgmCost::census) census_cost(left, right, pool);
        else bt_cost(left, right, pool);
        if (out.width() != w_ || out.height() != h_ || out.channels() != 1) out = Image<float>(w_, h_, 1);
        if (opt_.reference_kernels) {
            aggregate<false>(pool);
            select<false>(out, pool);
        } else {
            aggregate<true>(pool);
            select<true>(out, pool);
        }
        filter_speckles(out.view(), opt_.speckle_window, opt_.speckle_range, &labels_);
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

    // The aggregated cost volume of the last match, (H, W, D) with D innermost (for tests and tools).
    const std::vector<std::uint16_t>& aggregated_costs() const noexcept { return sum_; }
    const std::vector<std::uint16_t>& matching_costs() const noexcept { return cost_; }

private:
    std::uint16_t* cost_at(std::size_t y, std::size_t x) noexcept { return cost_.data() + (y * w_ + x) * d_; }
    std::uint16_t* sum_at(std::size_t y, std::size_t x) noexcept { return sum_.data() + (y * w_ + x) * d_; }

    void census_cost(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, ThreadPool* pool)
    {
        census_l_.resize(w_ * h_);
        census_r_.resize(w_ * h_);
        const int rx = opt_.census_radius_x, ry = opt_.census_radius_y;
        const auto dmin = std::ptrdiff_t(opt_.min_disparity);
        (void)dmin;
        parallel_for(pool, h_, [&](std::size_t y0, std::size_t y1) {
            detail::census_transform(left.data, w_, h_, left.stride, rx, ry, census_l_.data(), y0, y1);
            detail::census_transform(right.data, w_, h_, right.stride, rx, ry, census_r_.data(), y0, y1);
            // The right row reversed and padded on the far side with copies of its first pixel
            // (candidates left of the image match its border): candidate d of pixel x is then
            // rev[W - 1 - x + dmin + d], contiguous in d, a loop compilers vectorise.
            std::vector<std::uint64_t> rev(w_ + std::size_t(dmin) + d_);
            for (std::size_t y = y0; y < y1; ++y) {
                const std::uint64_t* cl = census_l_.data() + y * w_;
                const std::uint64_t* cr = census_r_.data() + y * w_;
                for (std::size_t i = 0; i < rev.size(); ++i) rev[i] = cr[i < w_ ? w_ - 1 - i : 0];
                for (std::size_t x = 0; x < w_; ++x) {
                    std::uint16_t* c = cost_at(y, x);
                    const std::uint64_t v = cl[x];
                    const std::uint64_t* r = rev.data() + (w_ - 1 - x + std::size_t(dmin));
                    for (std::size_t d = 0; d < d_; ++d) c[d] = std::uint16_t(std::popcount(v ^ r[d]));
                }
            }
        });
    }

    void bt_cost(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, ThreadPool* pool)
    {
        const auto dmin = std::ptrdiff_t(opt_.min_disparity);
        // Per-pixel costs into sum_ (scratch), then the block_size^2 box sum into cost_.
        parallel_for(pool, h_, [&](std::size_t y0, std::size_t y1) {
            std::vector<detail::BtRange> rl(w_), rr(w_);
            for (std::size_t y = y0; y < y1; ++y) {
                const std::uint8_t* il = left.row(y);
                const std::uint8_t* ir = right.row(y);
                detail::bt_ranges(il, w_, rl.data());
                detail::bt_ranges(ir, w_, rr.data());
                for (std::size_t x = 0; x < w_; ++x) {
                    std::uint16_t* c = sum_at(y, x);
                    for (std::size_t d = 0; d < d_; ++d) {
                        const auto xr = std::size_t(std::max<std::ptrdiff_t>(std::ptrdiff_t(x) - dmin - std::ptrdiff_t(d), 0));
                        c[d] = detail::bt_cost(il[x], rl[x], ir[xr], rr[xr]);
                    }
                }
            }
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
                        dst[x * d_ + d] = std::uint16_t(std::min<std::uint32_t>(acc, 0xFFFF - 2 * 16384u));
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
            const std::vector<int> up = opt_.paths == SgmPaths::eight ? std::vector<int>{-1, 0, 1}
                                      : opt_.paths == SgmPaths::four ? std::vector<int>{0}
                                                                     : std::vector<int>{};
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
        if (opt_.paths == SgmPaths::three_way) return;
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
        const int dmin = opt_.min_disparity;
        const std::size_t x_valid = std::size_t(dmin + opt_.num_disparities - 1);
        parallel_for(pool, h_, [&](std::size_t y0, std::size_t y1) {
            std::vector<std::uint16_t> rev_cost(w_ + d_), rev_d(w_ + d_);  // index w-1-xr, reversed
            for (std::size_t y = y0; y < y1; ++y) {
                std::fill(rev_cost.begin(), rev_cost.end(), detail::sgm_inf);
                float* o = &out(y, 0);
                for (std::size_t x = 0; x < w_; ++x) {
                    const std::uint16_t* sp = sum_at(y, x);
                    // Candidates d = 0..n-1 land on right pixels x - dmin - d >= 0.
                    if (x >= std::size_t(dmin)) {
                        const std::size_t n = std::min(d_, x - std::size_t(dmin) + 1), at = w_ - 1 - (x - std::size_t(dmin));
                        if constexpr (Simd) detail::sgm_track_right_simd(sp, n, rev_cost.data() + at, rev_d.data() + at);
                        else detail::sgm_track_right_scalar(sp, n, rev_cost.data() + at, rev_d.data() + at);
                    }
                    o[x] = invalid_disparity;
                    if (x < x_valid) continue;
                    const auto win = Simd ? detail::sgm_winner_simd(sp, d_, opt_.uniqueness) : detail::sgm_winner_scalar(sp, d_, opt_.uniqueness);
                    if (!win.unique) continue;
                    const std::size_t best = win.d;
                    float disp = float(dmin) + float(best);
                    if (opt_.subpixel && best > 0 && best + 1 < d_) {
                        const int a = sp[best - 1], b = sp[best], c = sp[best + 1];
                        const int denom = std::max(a + c - 2 * b, 1);
                        disp += float(a - c) / float(2 * denom);
                    }
                    o[x] = disp;
                }
                if (opt_.lr_max_diff >= 0) {
                    for (std::size_t x = x_valid; x < w_; ++x) {
                        if (!valid_disparity(o[x])) continue;
                        const int di = int(std::lround(o[x]));
                        const std::ptrdiff_t xr = std::ptrdiff_t(x) - di;
                        if (xr < 0) continue;
                        const std::size_t at = w_ - 1 - std::size_t(xr);
                        if (rev_cost[at] == detail::sgm_inf) continue;
                        const int dr = dmin + int(rev_d[at]);
                        if (std::abs(dr - di) > opt_.lr_max_diff) o[x] = invalid_disparity;
                    }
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
    std::vector<std::uint64_t> census_l_, census_r_;  // (H, W)
    std::vector<std::vector<std::uint16_t>> band_buf_, band_min_;  // per line band: L of the previous row
    std::vector<std::uint16_t> sweep_rows_[2], sweep_min_[2];       // per sweep: L of the previous row, per path
    std::vector<std::int32_t> labels_;                 // speckle filter regions
    Image<std::uint8_t> mirror_l_, mirror_r_;          // match_right's mirrored pair
};

}  // namespace parallax::vision
