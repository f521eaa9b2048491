// parallax/config.hpp: version, compiler checks and the only macros parallax defines.
//
// PARALLAX_ASSERT(cond, msg) checks data-dependent preconditions (a batch that does not fit a
// buffer, an index out of range). It throws parallax::Error, so a bad call never becomes undefined
// behaviour and never ends the program; define PARALLAX_NO_CHECKS to compile the checks away in
// hot loops once a program is trusted.
//   PARALLAX_ASSERT(x.batch() == y.batch(), "parallax::Linear: x and y must hold the same batch");
#pragma once

#include <stdexcept>
#include <string>

#if !defined(__cplusplus) || __cplusplus < 202002L
#error "parallax needs C++20 (GCC >= 12 or Clang >= 14): compile with -std=c++20"
#endif

#define PARALLAX_VERSION_MAJOR 0
#define PARALLAX_VERSION_MINOR 1
#define PARALLAX_VERSION_PATCH 0

#if defined(__GNUC__) || defined(__clang__)
#define PARALLAX_INLINE inline __attribute__((always_inline))
#define PARALLAX_NOINLINE __attribute__((noinline))
#define PARALLAX_RESTRICT __restrict__
#else
#define PARALLAX_INLINE inline
#define PARALLAX_NOINLINE
#define PARALLAX_RESTRICT
#endif

// GCC 12.2 reports its own AVX-512 intrinsics' `__Y = __Y` idiom as uninitialised (GCC PR 105593,
// fixed in GCC 13) once xsimd inlines them. PARALLAX_XSIMD_WARNINGS_OFF ... PARALLAX_XSIMD_WARNINGS_ON
// bracket xsimd's include (core/detail/simd_include.hpp) and our xsimd kernels, so the false positive is
// silenced there and nowhere else.
#if defined(__GNUC__) && !defined(__clang__)
#define PARALLAX_XSIMD_WARNINGS_OFF                                                                   \
    _Pragma("GCC diagnostic push") _Pragma("GCC diagnostic ignored \"-Wuninitialized\"") \
        _Pragma("GCC diagnostic ignored \"-Wmaybe-uninitialized\"")
#define PARALLAX_XSIMD_WARNINGS_ON _Pragma("GCC diagnostic pop")
#else
#define PARALLAX_XSIMD_WARNINGS_OFF
#define PARALLAX_XSIMD_WARNINGS_ON
#endif

// stb (Debian's libstb-dev) is compiled into every TU that reads or writes PNGs or draws text, as
// private static implementations (io/png.hpp, io/detail/font.hpp); its C code is not -Wall -Wextra
// clean, so its includes are bracketed by this pair, and the warnings stay on for our code.
#if defined(__GNUC__) || defined(__clang__)
#define PARALLAX_STB_WARNINGS_OFF                                      \
    _Pragma("GCC diagnostic push")                                     \
    _Pragma("GCC diagnostic ignored \"-Wunused-function\"")            \
    _Pragma("GCC diagnostic ignored \"-Wsign-compare\"")               \
    _Pragma("GCC diagnostic ignored \"-Wmissing-field-initializers\"") \
    _Pragma("GCC diagnostic ignored \"-Wimplicit-fallthrough\"")       \
    _Pragma("GCC diagnostic ignored \"-Wunused-parameter\"")           \
    _Pragma("GCC diagnostic ignored \"-Wunused-but-set-variable\"")    \
    _Pragma("GCC diagnostic ignored \"-Wcast-qual\"")                  \
    _Pragma("GCC diagnostic ignored \"-Wold-style-cast\"")             \
    _Pragma("GCC diagnostic ignored \"-Wdouble-promotion\"")           \
    _Pragma("GCC diagnostic ignored \"-Wconversion\"")                 \
    _Pragma("GCC diagnostic ignored \"-Wshadow\"")
#define PARALLAX_STB_WARNINGS_ON _Pragma("GCC diagnostic pop")
#else
#define PARALLAX_STB_WARNINGS_OFF
#define PARALLAX_STB_WARNINGS_ON
#endif

namespace parallax {

inline constexpr int version_major = PARALLAX_VERSION_MAJOR;
inline constexpr int version_minor = PARALLAX_VERSION_MINOR;
inline constexpr int version_patch = PARALLAX_VERSION_PATCH;

// The one exception type of parallax. `what()` starts with the component ("parallax::io: ...").
// io::Error derives from it, so a caller can catch either.
struct Error : std::runtime_error {
    using std::runtime_error::runtime_error;
};

namespace detail {
[[noreturn]] inline void assert_fail(const char* msg, const char* cond, const char* file, int line)
{
    throw Error(std::string(msg) + " [failed: " + cond + " at " + file + ":" + std::to_string(line) + "]");
}
}  // namespace detail

}  // namespace parallax

#if defined(PARALLAX_NO_CHECKS)
#define PARALLAX_ASSERT(cond, msg) ((void)0)
#else
#define PARALLAX_ASSERT(cond, msg) \
    ((cond) ? (void)0 : ::parallax::detail::assert_fail((msg), #cond, __FILE__, __LINE__))
#endif
