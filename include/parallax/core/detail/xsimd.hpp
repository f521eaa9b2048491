// parallax/core/detail/xsimd.hpp: <xsimd/xsimd.hpp>, included with GCC 12's false -Wuninitialized
// silenced (config.hpp's PARALLAX_XSIMD_WARNINGS_OFF says why), and not at all under PARALLAX_NO_SIMD.
// core/kernels.hpp and core/gemm.hpp include xsimd through it; their kernels bracket themselves with the same pair.
#pragma once

#include "parallax/config.hpp"

#if !defined(PARALLAX_NO_SIMD)
PARALLAX_XSIMD_WARNINGS_OFF
#include <xsimd/xsimd.hpp>
PARALLAX_XSIMD_WARNINGS_ON
#endif
