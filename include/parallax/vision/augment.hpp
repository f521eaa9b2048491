// parallax/vision/augment.hpp: the view-synthesis augmentations of SPEC §2 on [0,1] RGB tensors.
//
// Flip = mirror both images and swap left/right (the new left is the mirrored right image), so the
// pair stays a valid stereo pair. Colour jitter is torchvision 0.15's ColorJitter on float tensors
// (functional_tensor: brightness, contrast, saturation, hue in a random order); the thesis code ran it
// on PIL uint8 images, so results differ by rounding. One jitter per pair by default (Decision 5).
//   parallax::vision::StereoAugment aug;                        // flip p 0.5, jitter p 0.5
//   aug(left, right, b, rng.split(b));                          // Tensor<Shape<H, W, 3>> batches, sample b
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/tensor.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace parallax::vision {

// Factor ranges, torchvision's ColorJitter(brightness=(0.8, 1.2), contrast=..., saturation=..., hue=(-0.1, 0.1)).
struct ColorJitterOptions {
    std::array<double, 2> brightness{0.8, 1.2};
    std::array<double, 2> contrast{0.8, 1.2};
    std::array<double, 2> saturation{0.8, 1.2};
    std::array<double, 2> hue{-0.1, 0.1};  // fraction of the colour wheel, within [-0.5, 0.5]

    template <class V>
    void fields(V& v)
    {
        v("brightness", brightness);
        v("contrast", contrast);
        v("saturation", saturation);
        v("hue", hue);
    }
};

// One draw of ColorJitter.get_params: the op order (0 brightness, 1 contrast, 2 saturation, 3 hue) and the factors.
struct ColorJitterParams {
    std::array<std::uint8_t, 4> order{0, 1, 2, 3};
    float brightness = 1, contrast = 1, saturation = 1, hue = 0;
};

inline ColorJitterParams sample_color_jitter(const ColorJitterOptions& o, Rng& rng)
{
    PARALLAX_ASSERT(o.hue[0] >= -0.5 && o.hue[1] <= 0.5 && o.hue[0] <= o.hue[1],
                    "parallax::vision::ColorJitterOptions: hue must be a range within [-0.5, 0.5]");
    ColorJitterParams p;
    rng.shuffle(p.order.begin(), p.order.end());
    p.brightness = float(rng.uniform_double(o.brightness[0], o.brightness[1]));
    p.contrast = float(rng.uniform_double(o.contrast[0], o.contrast[1]));
    p.saturation = float(rng.uniform_double(o.saturation[0], o.saturation[1]));
    p.hue = float(rng.uniform_double(o.hue[0], o.hue[1]));
    return p;
}

namespace detail {

template <class T>
T grey(const T* px) noexcept  // torchvision rgb_to_grayscale on float (ITU-R 601-2 luma, no rounding)
{
    return T(0.2989) * px[0] + T(0.587) * px[1] + T(0.114) * px[2];
}
template <class T>
T blend(T img, T other, T ratio) noexcept  // torchvision _blend for float images
{
    return std::clamp(ratio * img + (T(1) - ratio) * other, T(0), T(1));
}

// torchvision _rgb2hsv -> shift h -> _hsv2rgb, for one pixel.
template <class T>
void shift_hue(T* px, T factor) noexcept
{
    const T r = px[0], g = px[1], b = px[2];
    const T maxc = std::max({r, g, b}), minc = std::min({r, g, b});
    const bool eqc = maxc == minc;
    const T cr = maxc - minc;
    const T s = cr / (eqc ? T(1) : maxc);
    const T div = eqc ? T(1) : cr;
    const T rc = (maxc - r) / div, gc = (maxc - g) / div, bc = (maxc - b) / div;
    T h = maxc == r ? bc - gc : maxc == g ? T(2) + rc - bc : T(4) + gc - rc;
    h = std::fmod(h / T(6) + T(1), T(1));
    h = h + factor;  // torch's % is a floor modulo: the result lies in [0, 1)
    h = h - std::floor(h);
    const T v = maxc;
    const T i = std::floor(h * T(6));
    const T f = h * T(6) - i;
    const T p = std::clamp(v * (T(1) - s), T(0), T(1));
    const T q = std::clamp(v * (T(1) - s * f), T(0), T(1));
    const T t = std::clamp(v * (T(1) - s * (T(1) - f)), T(0), T(1));
    switch (int(i) % 6) {
    case 0: px[0] = v, px[1] = t, px[2] = p; break;
    case 1: px[0] = q, px[1] = v, px[2] = p; break;
    case 2: px[0] = p, px[1] = v, px[2] = t; break;
    case 3: px[0] = p, px[1] = q, px[2] = v; break;
    case 4: px[0] = t, px[1] = p, px[2] = v; break;
    default: px[0] = v, px[1] = p, px[2] = q; break;
    }
}

}  // namespace detail

// Applies one jitter draw in place to `pixels` RGB pixels (pixels, 3) with values in [0, 1].
template <class T>
void color_jitter(T* rgb, std::size_t pixels, const ColorJitterParams& p)
{
    for (const std::uint8_t op : p.order) {
        switch (op) {
        case 0:
            for (std::size_t i = 0; i < 3 * pixels; ++i) rgb[i] = detail::blend(rgb[i], T(0), T(p.brightness));
            break;
        case 1: {
            double sum = 0;  // contrast blends with the mean grey level of the whole image
            for (std::size_t i = 0; i < pixels; ++i) sum += double(detail::grey(rgb + 3 * i));
            const T mean = T(sum / double(pixels));
            for (std::size_t i = 0; i < 3 * pixels; ++i) rgb[i] = detail::blend(rgb[i], mean, T(p.contrast));
            break;
        }
        case 2:
            for (std::size_t i = 0; i < pixels; ++i) {
                T* px = rgb + 3 * i;
                const T g = detail::grey(px);
                for (int c = 0; c < 3; ++c) px[c] = detail::blend(px[c], g, T(p.saturation));
            }
            break;
        default:
            if (p.hue != 0)  // torchvision returns the image untouched for a zero hue factor
                for (std::size_t i = 0; i < pixels; ++i) detail::shift_hue(rgb + 3 * i, T(p.hue));
            break;
        }
    }
}

template <std::size_t H, std::size_t W, class T>
void color_jitter(Tensor<Shape<H, W, 3>, T>& images, std::size_t b, const ColorJitterParams& p)
{
    PARALLAX_ASSERT(b < images.batch(), "parallax::vision::color_jitter: sample index past the batch");
    color_jitter(images.sample(b), H * W, p);
}

// Mirrors one (h, w, c) image left to right in place.
template <class T>
void mirror_horizontal(T* img, std::size_t h, std::size_t w, std::size_t c) noexcept
{
    for (std::size_t y = 0; y < h; ++y) {
        T* row = img + y * w * c;
        for (std::size_t x = 0; x < w / 2; ++x) std::swap_ranges(row + x * c, row + (x + 1) * c, row + (w - 1 - x) * c);
    }
}

// Sample b of both batches: mirror both images and swap them.
template <std::size_t H, std::size_t W, std::size_t C, class T>
void flip_swap(Tensor<Shape<H, W, C>, T>& left, Tensor<Shape<H, W, C>, T>& right, std::size_t b)
{
    PARALLAX_ASSERT(b < left.batch() && b < right.batch(), "parallax::vision::flip_swap: sample index past the batch");
    T* l = left.sample(b);
    T* r = right.sample(b);
    mirror_horizontal(l, H, W, C);
    mirror_horizontal(r, H, W, C);
    std::swap_ranges(l, l + H * W * C, r);
}

// The training-split augmentation of SPEC §2: flip+swap with p = flip, colour jitter with p = jitter,
// one draw for the pair or (per_image) one per image, as the thesis code does.
struct StereoAugment {
    double flip = 0.5;
    double jitter = 0.5;
    bool per_image = false;  // Decision 5: false follows the thesis text (Godard et al.), true the code
    ColorJitterOptions color;

    template <class V>
    void fields(V& v)
    {
        v("flip", flip);
        v("jitter", jitter);
        v("per_image", per_image);
        v("color", color);
    }

    // What one call decided, for logs and tests.
    struct Draw {
        bool flipped = false, jittered = false;
        ColorJitterParams left, right;
    };

    // Sample b of a batch; every decision comes from `rng` (give each sample its own split).
    template <std::size_t H, std::size_t W, class T>
    Draw operator()(Tensor<Shape<H, W, 3>, T>& left, Tensor<Shape<H, W, 3>, T>& right, std::size_t b, Rng rng) const
    {
        Draw d;
        Rng r_flip = rng.split(0), r_jit = rng.split(1), r_left = rng.split(2), r_right = rng.split(3);
        d.flipped = r_flip.bernoulli(flip);
        d.jittered = r_jit.bernoulli(jitter);
        if (d.flipped) flip_swap(left, right, b);
        if (d.jittered) {
            d.left = sample_color_jitter(color, r_left);
            d.right = per_image ? sample_color_jitter(color, r_right) : d.left;
            color_jitter(left, b, d.left);
            color_jitter(right, b, d.right);
        }
        return d;
    }
};

// Data grafting (Peng et al. 2021; SPEC §2, Decision 6), a batch-level augmentation, off by default:
// every pair i takes rows [g, H) of both images from a donor pair j != i, with g = k H / 5 and k uniform
// in {0, ..., 4} (the thesis code's `random.randint(0, 4) / 5`, whose upper bound is inclusive); with
// probability `roll` every image is then rolled up by g rows, so the donor's rows come first. Rows are
// whole epipolar lines, so a grafted pair is still a valid stereo pair. Donors are j = (i + s) mod B for
// one s in [1, B) per batch: a permutation without fixed points, so every pair is both donor and
// receiver. g = 0 (or a batch of one) changes nothing, since the whole pair would come from its donor.
//   parallax::vision::DataGraft graft{.enabled = true};
//   graft(left, right, rng.split(3));                           // the whole batch at once
struct DataGraft {
    bool enabled = false;
    double roll = 0.5;

    template <class V>
    void fields(V& v)
    {
        v("enabled", enabled);
        v("roll", roll);
    }

    struct Draw {
        std::size_t rows = 0;    // g: rows [0, g) stay, rows [g, H) come from the donor
        std::size_t offset = 0;  // s: the donor of pair i is (i + s) mod B
        bool rolled = false;
    };

    template <std::size_t H, std::size_t W, std::size_t C, class T>
    Draw operator()(Tensor<Shape<H, W, C>, T>& left, Tensor<Shape<H, W, C>, T>& right, Rng rng) const
    {
        PARALLAX_ASSERT(left.batch() == right.batch(), "parallax::vision::DataGraft: left and right must hold the same batch");
        const std::size_t n = left.batch();
        Draw d;
        Rng r_rows = rng.split(0), r_donor = rng.split(1), r_roll = rng.split(2);
        d.rows = H * std::size_t(r_rows.below(5)) / 5;
        d.offset = n > 1 ? 1 + std::size_t(r_donor.below(n - 1)) : 0;
        d.rolled = r_roll.bernoulli(roll);
        if (d.rows == 0 || n < 2) return d;
        const std::size_t row = W * C, keep = d.rows * row, moved = (H - d.rows) * row;
        std::vector<T> donors(n * moved);  // every receiver reads its donor's rows before they are overwritten
        for (auto* images : {&left, &right}) {
            for (std::size_t i = 0; i < n; ++i) std::copy_n(images->sample(i) + keep, moved, donors.data() + i * moved);
            for (std::size_t i = 0; i < n; ++i) {
                T* img = images->sample(i);
                std::copy_n(donors.data() + ((i + d.offset) % n) * moved, moved, img + keep);
                if (d.rolled) std::rotate(img, img + keep, img + H * row);
            }
        }
        return d;
    }
};

}  // namespace parallax::vision
