// parallax/optim/detail/update_kernels.hpp: the elementwise SGD and Adam(W) updates (implementation only).
//
// Each kernel sits next to its scalar reference. The Adam kernel uses xsimd because the compiler will
// not vectorise std::sqrt under -fmath-errno (GCC: "statement clobbers memory: __builtin_sqrtf");
// the SGD loops have no libm call and vectorise as written. Operation order follows PyTorch 1.13's
// single-tensor optimizers (torch/optim/adam.py, adamw.py, sgd.py) so results match to rounding.
//   parallax::optim::detail::adam_update(p, g, m, v, n, coeffs);
//   parallax::optim::detail::adam_update_reference(p, g, m, v, n, coeffs);   // the same, scalar
#pragma once

#include "parallax/config.hpp"

#include "parallax/core/detail/simd_include.hpp"

#include <cmath>
#include <cstddef>

namespace parallax::optim::detail {

// Per-parameter scalars, computed in double and rounded to T as PyTorch rounds Python floats.
template <class T>
struct AdamCoeffs {
    T decay = T(1);        // AdamW's p *= 1 - lr * wd (1 for Adam)
    T weight_decay = T(0); // Adam's g += wd * p (0 for AdamW)
    T beta1 = T(0.9), one_minus_beta1 = T(0.1);
    T beta2 = T(0.999), one_minus_beta2 = T(0.001);
    T bias_correction2_sqrt = T(1);  // sqrt(1 - beta2^t)
    T eps = T(1e-8);
    T neg_step_size = T(0);          // -lr / (1 - beta1^t)
};

template <class T>
void adam_update_reference(T* PARALLAX_RESTRICT p, const T* PARALLAX_RESTRICT g, T* PARALLAX_RESTRICT m,
                           T* PARALLAX_RESTRICT v, std::size_t n, const AdamCoeffs<T>& c)
{
    for (std::size_t i = 0; i < n; ++i) {
        const T pi = p[i] * c.decay;
        const T gi = g[i] + c.weight_decay * pi;
        const T mi = m[i] * c.beta1 + gi * c.one_minus_beta1;
        const T vi = v[i] * c.beta2 + (gi * gi) * c.one_minus_beta2;
        m[i] = mi;
        v[i] = vi;
        const T denom = std::sqrt(vi) / c.bias_correction2_sqrt + c.eps;
        p[i] = pi + c.neg_step_size * (mi / denom);
    }
}

template <class T>
void adam_update(T* PARALLAX_RESTRICT p, const T* PARALLAX_RESTRICT g, T* PARALLAX_RESTRICT m,
                 T* PARALLAX_RESTRICT v, std::size_t n, const AdamCoeffs<T>& c)
{
    std::size_t done = 0;
#if !defined(XSIMD_NO_SUPPORTED_ARCHITECTURE)
    if constexpr (xsimd::has_simd_register<T>::value) {
        using B = xsimd::batch<T>;
        constexpr std::size_t w = B::size;
        const B decay(c.decay), wd(c.weight_decay), b1(c.beta1), omb1(c.one_minus_beta1), b2(c.beta2),
            omb2(c.one_minus_beta2), bc2(c.bias_correction2_sqrt), eps(c.eps), step(c.neg_step_size);
        const std::size_t vec = n - n % w;
        for (; done < vec; done += w) {
            const B pi = B::load_unaligned(p + done) * decay;
            const B gi = B::load_unaligned(g + done) + wd * pi;
            const B mi = B::load_unaligned(m + done) * b1 + gi * omb1;
            const B vi = B::load_unaligned(v + done) * b2 + (gi * gi) * omb2;
            mi.store_unaligned(m + done);
            vi.store_unaligned(v + done);
            const B denom = xsimd::sqrt(vi) / bc2 + eps;
            (pi + step * (mi / denom)).store_unaligned(p + done);
        }
    }
#endif
    adam_update_reference(p + done, g + done, m + done, v + done, n - done, c);
}

template <class T>
struct SgdCoeffs {
    T neg_lr = T(0);
    T weight_decay = T(0);
    T momentum = T(0);
    T one_minus_dampening = T(1);
    bool use_momentum = false;
    bool nesterov = false;
    bool first_step = false;  // PyTorch starts the momentum buffer as a copy of d_p (no dampening)
};

// d = g + wd p; buf = first ? d : mu buf + (1 - dampening) d; d = nesterov ? d + mu buf : buf; p -= lr d.
template <class T>
void sgd_update(T* PARALLAX_RESTRICT p, const T* PARALLAX_RESTRICT g, T* PARALLAX_RESTRICT buf, std::size_t n,
                const SgdCoeffs<T>& c)
{
    const T wd = c.weight_decay, mu = c.momentum, omd = c.one_minus_dampening, neg_lr = c.neg_lr;
    if (!c.use_momentum) {
        for (std::size_t i = 0; i < n; ++i) p[i] = p[i] + neg_lr * (g[i] + wd * p[i]);
        return;
    }
    // Three loops, so each body is branch-free and vectorises.
    if (c.first_step) {
        for (std::size_t i = 0; i < n; ++i) buf[i] = g[i] + wd * p[i];
    } else {
        for (std::size_t i = 0; i < n; ++i) buf[i] = buf[i] * mu + (g[i] + wd * p[i]) * omd;
    }
    if (c.nesterov) {
        for (std::size_t i = 0; i < n; ++i) p[i] = p[i] + neg_lr * ((g[i] + wd * p[i]) + buf[i] * mu);
    } else {
        for (std::size_t i = 0; i < n; ++i) p[i] = p[i] + neg_lr * buf[i];
    }
}

}  // namespace parallax::optim::detail
