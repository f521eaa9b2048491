// parallax/vision/lpips.hpp: LPIPS v0.1 with VGG16 features (Zhang et al. 2018, "The Unreasonable
// Effectiveness of Deep Features as a Perceptual Metric"), as lpips 0.1.4 / torchmetrics compute it.
//
// Input: two batches of (H, W, 3) images in [0, 1] (normalize=True: mapped to 2x - 1, then the
// ScalingLayer). Features at relu1_2, relu2_2, relu3_3, relu4_3, relu5_3 are unit-normalised over
// channels (eps 1e-10), squared differences weighted by the 1x1 "lin" layers, averaged over space and
// summed over layers: one distance per sample. Weights come from the user (load_lpips_weights); the
// names are the lpips module's state_dict ("net.slice1.0.weight", "lin0.model.1.weight").
//   parallax::vision::Lpips<96, 320> lpips; parallax::vision::load_lpips_weights(lpips, "lpips_vgg.safetensors");
//   std::vector<double> d = lpips.distance(pred, target, cache, ctx);
#pragma once

#include "parallax/autodiff/param.hpp"
#include "parallax/core/context.hpp"
#include "parallax/io/safetensors.hpp"
#include "parallax/layers/conv2d.hpp"
#include "parallax/layers/max_pool2d.hpp"
#include "parallax/layers/relu.hpp"
#include "parallax/nets/sequential.hpp"

#include <cmath>
#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace parallax::vision {

template <std::size_t H, std::size_t W, class T = float>
struct Lpips {
    static_assert(H >= 16 && W >= 16, "parallax::vision::Lpips: VGG16 pools four times; images must be at least 16x16");
    using in_shape = Shape<H, W, 3>;
    template <std::size_t C>
    using Conv = Conv2d<C, 3, 1, 1>;
    // The five slices of torchvision's vgg16().features that lpips cuts: [0,4) [4,9) [9,16) [16,23) [23,30).
    using Slice1 = SequentialLayer<in_shape, T, Conv<64>, ReLU, Conv<64>, ReLU>;
    using Slice2 = SequentialLayer<typename Slice1::out_shape, T, MaxPool2d<2>, Conv<128>, ReLU, Conv<128>, ReLU>;
    using Slice3 = SequentialLayer<typename Slice2::out_shape, T, MaxPool2d<2>, Conv<256>, ReLU, Conv<256>, ReLU, Conv<256>, ReLU>;
    using Slice4 = SequentialLayer<typename Slice3::out_shape, T, MaxPool2d<2>, Conv<512>, ReLU, Conv<512>, ReLU, Conv<512>, ReLU>;
    using Slice5 = SequentialLayer<typename Slice4::out_shape, T, MaxPool2d<2>, Conv<512>, ReLU, Conv<512>, ReLU, Conv<512>, ReLU>;
    static constexpr std::size_t slice_offset[5] = {0, 4, 9, 16, 23};

    Slice1 slice1;
    Slice2 slice2;
    Slice3 slice3;
    Slice4 slice4;
    Slice5 slice5;
    Param<Shape<1, 1, 1, 64>, T> lin0;   // 1x1 conv to one channel, no bias: (1, 1, 1, C) OHWI
    Param<Shape<1, 1, 1, 128>, T> lin1;
    Param<Shape<1, 1, 1, 256>, T> lin2;
    Param<Shape<1, 1, 1, 512>, T> lin3;
    Param<Shape<1, 1, 1, 512>, T> lin4;

    struct Features {
        Tensor<typename Slice1::out_shape, T> f1;
        Tensor<typename Slice2::out_shape, T> f2;
        Tensor<typename Slice3::out_shape, T> f3;
        Tensor<typename Slice4::out_shape, T> f4;
        Tensor<typename Slice5::out_shape, T> f5;
    };
    struct Cache {
        Tensor<in_shape, T> scaled;
        typename Slice1::Cache c1;
        typename Slice2::Cache c2;
        typename Slice3::Cache c3;
        typename Slice4::Cache c4;
        typename Slice5::Cache c5;
        Features a, b;
    };

    // One LPIPS distance per sample of the batch.
    std::vector<double> distance(const Tensor<in_shape, T>& x0, const Tensor<in_shape, T>& x1, Cache& cache, Context& ctx) const
    {
        PARALLAX_ASSERT(x0.batch() == x1.batch(), "parallax::vision::Lpips: both batches must hold the same number of images");
        features(x0, cache.a, cache, ctx);
        features(x1, cache.b, cache, ctx);
        std::vector<double> d(x0.batch(), 0.0);
        layer_distance(cache.a.f1, cache.b.f1, lin0, d);
        layer_distance(cache.a.f2, cache.b.f2, lin1, d);
        layer_distance(cache.a.f3, cache.b.f3, lin2, d);
        layer_distance(cache.a.f4, cache.b.f4, lin3, d);
        layer_distance(cache.a.f5, cache.b.f5, lin4, d);
        return d;
    }

    template <class F>
    void visit_parameters(F&& f)
    {
        visit_slice(slice1, 1, f);
        visit_slice(slice2, 2, f);
        visit_slice(slice3, 3, f);
        visit_slice(slice4, 4, f);
        visit_slice(slice5, 5, f);
        f("lin0.model.1.weight", lin0);
        f("lin1.model.1.weight", lin1);
        f("lin2.model.1.weight", lin2);
        f("lin3.model.1.weight", lin3);
        f("lin4.model.1.weight", lin4);
    }

private:
    // lpips' slices keep torchvision's global module indices ("net.slice2.5.weight"); our Sequential
    // counts from 0 in each slice, so the local index is shifted by the slice's offset.
    template <class S, class F>
    static void visit_slice(S& s, std::size_t k, F& f)
    {
        s.visit_parameters([&](std::string_view name, auto& p) {
            const auto dot = name.find('.');
            const std::size_t local = std::stoul(std::string(name.substr(0, dot)));
            const std::string full = "net.slice" + std::to_string(k) + "." + std::to_string(local + slice_offset[k - 1]) + std::string(name.substr(dot));
            f(std::string_view(full), p);
        });
    }

    void features(const Tensor<in_shape, T>& x, Features& out, Cache& cache, Context& ctx) const
    {
        // lpips' ScalingLayer after torchmetrics' normalize (x -> 2x - 1).
        static constexpr double shift[3] = {-.030, -.088, -.188}, scale[3] = {.458, .448, .450};
        cache.scaled.resize(x.batch());
        for (std::size_t i = 0; i < x.size(); ++i) {
            const std::size_t c = i % 3;
            cache.scaled[i] = T((2.0 * double(x[i]) - 1.0 - shift[c]) / scale[c]);
        }
        slice1.forward(cache.scaled, out.f1, cache.c1, ctx);
        slice2.forward(out.f1, out.f2, cache.c2, ctx);
        slice3.forward(out.f2, out.f3, cache.c3, ctx);
        slice4.forward(out.f3, out.f4, cache.c4, ctx);
        slice5.forward(out.f4, out.f5, cache.c5, ctx);
    }

    template <class Fs, class L>
    static void layer_distance(const Fs& a, const Fs& b, const L& lin, std::vector<double>& d)
    {
        using S = typename Fs::shape;
        constexpr std::size_t hw = S::dim(0) * S::dim(1), c = S::dim(2);
        for (std::size_t n = 0; n < a.batch(); ++n) {
            double sum = 0;
            for (std::size_t p = 0; p < hw; ++p) {
                const T* u = a.sample(n) + p * c;
                const T* v = b.sample(n) + p * c;
                double nu = 0, nv = 0;
                for (std::size_t k = 0; k < c; ++k) nu += double(u[k]) * u[k], nv += double(v[k]) * v[k];
                nu = std::sqrt(nu) + 1e-10, nv = std::sqrt(nv) + 1e-10;
                double acc = 0;
                for (std::size_t k = 0; k < c; ++k) {
                    const double e = double(u[k]) / nu - double(v[k]) / nv;
                    acc += double(lin.value[k]) * e * e;
                }
                sum += acc;
            }
            d[n] += sum / double(hw);
        }
    }
};

// Loads user-supplied LPIPS weights (scripts/convert_lpips_weights.py writes them from torchvision's
// vgg16 and lpips' vgg.pth). Every tensor must be there: a half-loaded metric would be silently wrong.
template <std::size_t H, std::size_t W, class T>
void load_lpips_weights(Lpips<H, W, T>& lpips, const std::filesystem::path& file)
{
    io::load_safetensors(file, lpips, true);
}

// The line reports print where LPIPS could not be computed (Decision 10).
inline constexpr std::string_view lpips_not_computed = "LPIPS: not computed (no weights)";

}  // namespace parallax::vision
