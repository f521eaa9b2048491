// parallax/layers/detail/patch_shuffle.hpp: the copy between a token map and its s x s patches, shared by
// PatchMerge (s = 2, map -> patches) and PatchExpand (patches -> map).
//
// One out-of-line function for every layer shape, its sizes passed at run time: with them as template
// constants Clang unrolled each layer's loops into hundreds of fixed-size copies (2.6 s of a Swin
// net's 18 s compile), for a memory-bound pass that moves a few kB per sample.
#pragma once

#include "parallax/config.hpp"

#include <algorithm>
#include <cstddef>

namespace parallax::detail {

// The map (h s, w s, run) and its patches (h, w, s * s, run): patch (i, j), slot q holds map pixel
// (i s + r, j s + c), where (r, c) = (q % s, q / s) when column_major (Swin's merging order x0, x1, x2,
// x3 = (0, 0), (1, 0), (0, 1), (1, 1)), else (q / s, q % s) (einops' (p1 p2 c) in Swin-Unet's expanding).
template <class T>
PARALLAX_NOINLINE void patch_shuffle(const T* from, T* to, std::size_t h, std::size_t w, std::size_t s, std::size_t run,
                                     bool column_major, bool to_patches) noexcept
{
    for (std::size_t i = 0; i < h; ++i)
        for (std::size_t j = 0; j < w; ++j)
            for (std::size_t q = 0; q < s * s; ++q) {
                const std::size_t r = column_major ? q % s : q / s, c = column_major ? q / s : q % s;
                const std::size_t map = ((i * s + r) * w * s + j * s + c) * run, patch = ((i * w + j) * s * s + q) * run;
                if (to_patches) std::copy_n(from + map, run, to + patch);
                else std::copy_n(from + patch, run, to + map);
            }
}

}  // namespace parallax::detail
