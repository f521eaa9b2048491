// parallax/io/detail/json_input.hpp: the one way parallax turns untrusted JSON text into values.
//
// Every loader that reads JSON (configs, safetensors headers, checkpoint metadata, stereo-folder
// manifests) parses through parse_json_text and reads integers through json_integer, so the rules
// hold everywhere: nesting is bounded before nlohmann builds anything (its dump() and comparisons
// recurse, and a 100 MB header of '[' would otherwise blow the stack), every nlohmann exception
// (parse_error, out_of_range for 1e400, ...) becomes io::Error naming the file, and an integer is
// range-checked before any conversion (nlohmann's get<std::size_t>() of 1e30 is undefined behaviour).
//   auto j = parallax::io::detail::parse_json_text<nlohmann::json>(text, "manifest.json");
//   auto w = parallax::io::detail::json_integer<std::size_t>(j.at("width"), "manifest.json", "width");
#pragma once

#include "parallax/io/error.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>

namespace parallax::io::detail {

// Deeper than any file parallax writes (a config is 4 levels, a safetensors header 3).
inline constexpr std::size_t json_max_depth = 64;

// The deepest bracket nesting of the text, counted outside strings. The parser's depth at any point
// is at most this, so checking it first bounds the recursion of everything that later walks the value.
inline std::size_t json_nesting_depth(std::string_view text) noexcept
{
    std::size_t depth = 0, deepest = 0;
    bool in_string = false, escaped = false;
    for (const char ch : text) {
        if (in_string) {
            if (escaped) escaped = false;
            else if (ch == '\\') escaped = true;
            else if (ch == '"') in_string = false;
        } else if (ch == '"') {
            in_string = true;
        } else if (ch == '[' || ch == '{') {
            if (++depth > deepest) deepest = depth;
        } else if ((ch == ']' || ch == '}') && depth > 0) {
            --depth;  // an unbalanced close fails the parse anyway
        }
    }
    return deepest;
}

// Whether text is well-formed UTF-8 (no overlong forms, surrogates or code points past U+10FFFF), the
// rule nlohmann's parser enforces on input and its dump() on output. A string that did not come
// through the parser (a command-line override) must pass it, or writing the config back would throw.
inline bool is_utf8(std::string_view text) noexcept
{
    for (std::size_t i = 0; i < text.size();) {
        const auto c = static_cast<unsigned char>(text[i]);
        std::size_t n;
        std::uint32_t cp;
        if (c < 0x80) n = 0, cp = c;
        else if ((c & 0xE0) == 0xC0) n = 1, cp = c & 0x1Fu;
        else if ((c & 0xF0) == 0xE0) n = 2, cp = c & 0x0Fu;
        else if ((c & 0xF8) == 0xF0) n = 3, cp = c & 0x07u;
        else return false;
        if (n > 0 && text.size() - i <= n) return false;  // the sequence runs past the end
        for (std::size_t k = 1; k <= n; ++k) {
            const auto d = static_cast<unsigned char>(text[i + k]);
            if ((d & 0xC0) != 0x80) return false;
            cp = (cp << 6) | (d & 0x3Fu);
        }
        static constexpr std::uint32_t min_of[4] = {0, 0x80, 0x800, 0x10000};
        if (cp < min_of[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
        i += n + 1;
    }
    return true;
}

// nlohmann's message without its "[json.exception.parse_error.101] " id: ours goes in front.
inline std::string json_reason(const nlohmann::json::exception& e)
{
    std::string what = e.what();
    if (const auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    return what;
}

// Parses text into BasicJson (nlohmann::json or ordered_json); any failure is io::Error("format", source).
template <class BasicJson>
BasicJson parse_json_text(std::string_view text, std::string_view source, bool ignore_comments = false,
                          std::size_t max_depth = json_max_depth)
{
    if (const std::size_t d = json_nesting_depth(text); d > max_depth)
        throw Error("format", source, "JSON nested " + std::to_string(d) + " levels deep, more than the limit of " + std::to_string(max_depth));
    try {
        return BasicJson::parse(text.begin(), text.end(), nullptr, true, ignore_comments);
    } catch (const nlohmann::json::exception& e) {
        throw Error("format", source, "invalid JSON: " + json_reason(e));
    }
}

// A short description of a value for messages. Containers are never printed: they may be huge.
template <class BasicJson>
std::string json_describe(const BasicJson& j)
{
    switch (j.type()) {
        case nlohmann::json::value_t::null: return "null";
        case nlohmann::json::value_t::boolean: return std::string("a boolean (") + (j.template get<bool>() ? "true" : "false") + ")";
        case nlohmann::json::value_t::string: {
            const auto& s = j.template get_ref<const std::string&>();
            return s.size() <= 40 ? "a string (\"" + s + "\")" : std::string("a string");
        }
        case nlohmann::json::value_t::array: return "an array of " + std::to_string(j.size());
        case nlohmann::json::value_t::object: return "an object";
        case nlohmann::json::value_t::binary: return "binary data";
        default: return "a number (" + j.dump() + ")";  // a scalar: dump() is short and flat
    }
}

// The value as an Int, or io::Error("type", source, "<path>: expected ..."). 1e5 and 100.0 are
// integers; 1.5, 1e30 and -1 (for an unsigned type) are not. The range test compares with exact
// powers of two before converting, so no float-to-integer conversion can overflow.
template <class Int, class BasicJson>
Int json_integer(const BasicJson& j, std::string_view source, std::string_view path)
{
    static_assert(std::is_integral_v<Int> && !std::is_same_v<Int, bool>, "parallax::io::json_integer: an integer type");
    using Lim = std::numeric_limits<Int>;
    const std::string where(path.empty() ? "(top level)" : path);
    auto out_of_range = [&] {
        throw Error("type", source, where + ": expected an integer in [" + std::to_string(Lim::min()) + ", " + std::to_string(Lim::max()) +
                                        "], got " + json_describe(j));
    };
    if (j.is_number_unsigned()) {
        const std::uint64_t u = j.template get<std::uint64_t>();
        if (u > static_cast<std::uint64_t>(Lim::max())) out_of_range();
        return static_cast<Int>(u);
    }
    if (j.is_number_integer()) {
        const std::int64_t s = j.template get<std::int64_t>();
        if constexpr (Lim::is_signed) {
            if (s < static_cast<std::int64_t>(Lim::min()) || s > static_cast<std::int64_t>(Lim::max())) out_of_range();
        } else {
            if (s < 0 || static_cast<std::uint64_t>(s) > static_cast<std::uint64_t>(Lim::max())) out_of_range();
        }
        return static_cast<Int>(s);
    }
    if (!j.is_number_float()) throw Error("type", source, where + ": expected an integer, got " + json_describe(j));
    const double v = j.template get<double>();
    if (!std::isfinite(v) || std::floor(v) != v) throw Error("type", source, where + ": expected an integer, got " + json_describe(j));
    const double top = std::ldexp(1.0, Lim::digits);  // 2^digits, exact: the first value past the range
    if (v >= top || v < (Lim::is_signed ? -top : 0.0)) out_of_range();
    return static_cast<Int>(v);
}

// The value as a finite floating-point F, or io::Error("type"): a double of 1e300 read into a float
// would otherwise be undefined behaviour, and a NaN size or focal length is never meant.
template <class F, class BasicJson>
F json_number(const BasicJson& j, std::string_view source, std::string_view path)
{
    static_assert(std::is_floating_point_v<F>, "parallax::io::json_number: a floating-point type");
    const std::string where(path.empty() ? "(top level)" : path);
    if (!j.is_number()) throw Error("type", source, where + ": expected a number, got " + json_describe(j));
    const double v = j.template get<double>();
    if (!std::isfinite(v) || std::fabs(v) > static_cast<double>(std::numeric_limits<F>::max()))
        throw Error("type", source, where + ": " + j.dump() + " is out of range for a " + (sizeof(F) == 4 ? "float" : "double"));
    return static_cast<F>(v);
}

}  // namespace parallax::io::detail
