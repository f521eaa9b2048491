// parallax/core/detail/simd_include.hpp: the one place that includes Debian's <xsimd/xsimd.hpp>, with GCC 12's
// false -Wuninitialized silenced (config.hpp's PARALLAX_XSIMD_WARNINGS_OFF says why). Every header with xsimd
// kernels includes xsimd through it, and the kernels bracket themselves with the same pair. PARALLAX_NO_SIMD
// does not drop the include (render/ and vision/ write their kernels in xsimd's types, whose scalar batch
// exists on every target); it makes core/ and layers/ pick their scalar references.
#pragma once

#include "parallax/config.hpp"

PARALLAX_XSIMD_WARNINGS_OFF
#include <xsimd/xsimd.hpp>
PARALLAX_XSIMD_WARNINGS_ON
