// Shared by the CNN block tests: the blocks' pieces written as plain loops over channels-last images
// (conv with zero padding, BatchNorm in both modes, ReLU, nearest x2 upsampling, sigmoid).
#pragma once

#include "parallax/core/tensor.hpp"

#include <cmath>
#include <cstddef>
#include <vector>

namespace naive {

// A batch of images as plain vectors: [b][h][w][c].
struct Image {
    std::size_t n, h, w, c;
    std::vector<double> v;
    Image(std::size_t n_, std::size_t h_, std::size_t w_, std::size_t c_) : n(n_), h(h_), w(w_), c(c_), v(n_ * h_ * w_ * c_, 0.0) {}
    double& at(std::size_t b, std::size_t i, std::size_t j, std::size_t k) { return v[((b * h + i) * w + j) * c + k]; }
    double at(std::size_t b, std::size_t i, std::size_t j, std::size_t k) const { return v[((b * h + i) * w + j) * c + k]; }
};

template <class S>
Image from(const parallax::Tensor<S, double>& t)
{
    Image im(t.batch(), S::dim(0), S::dim(1), S::dim(2));
    for (std::size_t i = 0; i < t.size(); ++i) im.v[i] = t[i];
    return im;
}

// weight OHWI (out, k, k, c), stride 1, padding k / 2.
inline Image conv(const Image& x, const double* weight, const double* bias, std::size_t out, std::size_t k)
{
    Image y(x.n, x.h, x.w, out);
    const auto pad = std::ptrdiff_t(k / 2);
    for (std::size_t b = 0; b < x.n; ++b)
        for (std::size_t i = 0; i < x.h; ++i)
            for (std::size_t j = 0; j < x.w; ++j)
                for (std::size_t o = 0; o < out; ++o) {
                    double acc = bias[o];
                    for (std::size_t kh = 0; kh < k; ++kh)
                        for (std::size_t kw = 0; kw < k; ++kw) {
                            const auto ii = std::ptrdiff_t(i + kh) - pad, jj = std::ptrdiff_t(j + kw) - pad;
                            if (ii < 0 || jj < 0 || ii >= std::ptrdiff_t(x.h) || jj >= std::ptrdiff_t(x.w)) continue;
                            for (std::size_t c = 0; c < x.c; ++c)
                                acc += weight[((o * k + kh) * k + kw) * x.c + c] * x.at(b, std::size_t(ii), std::size_t(jj), c);
                        }
                    y.at(b, i, j, o) = acc;
                }
    return y;
}

// train: the batch's biased statistics; eval: the given running ones.
inline Image batch_norm(const Image& x, const double* weight, const double* bias, const double* running_mean,
                        const double* running_var, bool train)
{
    Image y = x;
    const std::size_t rows = x.n * x.h * x.w;
    for (std::size_t c = 0; c < x.c; ++c) {
        double mean = 0, var = 0;
        if (train) {
            for (std::size_t r = 0; r < rows; ++r) mean += x.v[r * x.c + c] / double(rows);
            for (std::size_t r = 0; r < rows; ++r) var += (x.v[r * x.c + c] - mean) * (x.v[r * x.c + c] - mean) / double(rows);
        } else {
            mean = running_mean[c];
            var = running_var[c];
        }
        for (std::size_t r = 0; r < rows; ++r) y.v[r * x.c + c] = (x.v[r * x.c + c] - mean) / std::sqrt(var + 1e-5) * weight[c] + bias[c];
    }
    return y;
}

inline Image relu(Image x)
{
    for (auto& v : x.v) v = v > 0 ? v : 0;
    return x;
}

inline Image sigmoid(Image x)
{
    for (auto& v : x.v) v = 1 / (1 + std::exp(-v));
    return x;
}

inline Image upsample2x(const Image& x)
{
    Image y(x.n, 2 * x.h, 2 * x.w, x.c);
    for (std::size_t b = 0; b < x.n; ++b)
        for (std::size_t i = 0; i < y.h; ++i)
            for (std::size_t j = 0; j < y.w; ++j)
                for (std::size_t c = 0; c < x.c; ++c) y.at(b, i, j, c) = x.at(b, i / 2, j / 2, c);
    return y;
}

}  // namespace naive
