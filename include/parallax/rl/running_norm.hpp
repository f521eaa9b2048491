// parallax/rl/running_norm.hpp: observation normalisation by running mean and variance (SB3 VecNormalize).
//
// update() folds a batch into the statistics with Chan et al.'s parallel algorithm (the count
// starts at 1e-4 as in SB3); normalize() maps x to clip((x - mean) / sqrt(var + 1e-8), +-clip). The
// statistics are plain values, so a checkpoint stores and restores them exactly; evaluation
// normalises with frozen statistics.
//   parallax::rl::RunningNorm<3> norm; norm.update(batch, n); norm.normalize(obs, out);
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

namespace parallax::rl {

template <std::size_t Dim>
struct RunningNorm {
    std::array<double, Dim> mean{};
    std::array<double, Dim> var = [] { std::array<double, Dim> v; v.fill(1.0); return v; }();
    double count = 1e-4;
    double clip = 10.0;

    void update(const float* x, std::size_t n)
    {
        if (n == 0) return;
        for (std::size_t d = 0; d < Dim; ++d) {
            double m = 0, v = 0;
            for (std::size_t i = 0; i < n; ++i) m += x[i * Dim + d];
            m /= double(n);
            for (std::size_t i = 0; i < n; ++i) v += (x[i * Dim + d] - m) * (x[i * Dim + d] - m);
            v /= double(n);
            const double delta = m - mean[d], total = count + double(n);
            mean[d] += delta * double(n) / total;
            var[d] = (var[d] * count + v * double(n) + delta * delta * count * double(n) / total) / total;
        }
        count += double(n);
    }

    void normalize(const float* x, float* y, std::size_t n = 1) const
    {
        for (std::size_t i = 0; i < n; ++i)
            for (std::size_t d = 0; d < Dim; ++d)
                y[i * Dim + d] = float(std::clamp((x[i * Dim + d] - mean[d]) / std::sqrt(var[d] + 1e-8), -clip, clip));
    }
};

}  // namespace parallax::rl
