// parallax/io/detail/json_input.hpp: the one JSON type of parallax, and the one way untrusted JSON text
// becomes a value.
//
// Every loader that reads JSON (configs, safetensors headers, checkpoint metadata, stereo-folder
// manifests) parses through parse_json_text and reads integers through json_integer, so the rules
// hold everywhere: nesting is bounded while the value is built (nlohmann's dump() and comparisons
// recurse, and a 100 MB header of '[' would otherwise blow the stack), an object's keys are indexed as
// they arrive (see JsonBuilder), every nlohmann exception (parse_error, out_of_range for 1e400, ...)
// becomes io::Error naming the file, and an integer is range-checked before any conversion
// (nlohmann's get<std::size_t>() of 1e30 is undefined behaviour).
//   auto j = parallax::io::detail::parse_json_text(text, "manifest.json");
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
#include <unordered_map>
#include <utility>
#include <vector>

namespace parallax::io {

// Objects keep their keys in the order written, so a dumped config reads like its struct and a
// safetensors header lists its tensors as the file did. One type for every document: each
// nlohmann type a program uses is a parser, a serializer and a DOM compiled again.
using Json = nlohmann::ordered_json;

}  // namespace parallax::io

namespace parallax::io::detail {

// Deeper than any file parallax writes (a config is 4 levels, a safetensors header 3).
inline constexpr std::size_t json_max_depth = 64;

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

// Builds the value from the parser's events. nlohmann's own builder finds each key of an ordered_json
// object by linear search, so an object of n keys costs n^2/2 string comparisons (measured: 100,000
// keys, a 1 MB config, 8 s; the 256 MB that read_json accepts, days). This one indexes the keys of
// every open object, so any text costs time linear in its size, and stops at the depth limit as it
// goes, which also holds for text with comments (no scan of the raw text can tell a quote in a comment
// from one that opens a string). A repeated key keeps its first place and its last value, as
// nlohmann's builder does.
class JsonBuilder {
public:
    explicit JsonBuilder(std::size_t max_depth) : max_depth_(max_depth) {}

    bool null() { return put(nullptr), true; }
    bool boolean(bool v) { return put(v), true; }
    bool number_integer(Json::number_integer_t v) { return put(v), true; }
    bool number_unsigned(Json::number_unsigned_t v) { return put(v), true; }
    bool number_float(Json::number_float_t v, const std::string&) { return put(v), true; }
    bool string(std::string& v) { return put(std::move(v)), true; }
    bool binary(Json::binary_t& v) { return put(std::move(v)), true; }  // JSON text has none; the interface asks
    bool start_object(std::size_t) { return open(Json::object(), true); }
    bool start_array(std::size_t) { return open(Json::array(), false); }
    bool key(std::string& k)
    {
        key_ = std::move(k);
        return true;
    }
    bool end_object()
    {
        open_.pop_back();
        keys_.pop_back();
        return true;
    }
    bool end_array()
    {
        open_.pop_back();
        return true;
    }
    template <class Exception>
    bool parse_error(std::size_t, const std::string&, const Exception& e)
    {
        error_ = "invalid JSON: " + json_reason(e);
        return false;
    }

    Json& value() { return root_; }
    const std::string& error() const { return error_; }

private:
    // Places v where the parser is (the root, the next array element, or the value of the last key).
    template <class V>
    Json* put(V&& v)
    {
        if (open_.empty()) {
            root_ = Json(std::forward<V>(v));
            return &root_;
        }
        Json& top = *open_.back();
        if (top.is_array()) {
            auto& a = top.get_ref<Json::array_t&>();
            a.emplace_back(std::forward<V>(v));
            return &a.back();
        }
        auto& o = top.get_ref<Json::object_t&>();
        const auto [at, fresh] = keys_.back().try_emplace(key_, o.size());
        if (!fresh) return &((o.begin() + static_cast<std::ptrdiff_t>(at->second))->second = Json(std::forward<V>(v)));
        o.Container::emplace_back(std::move(key_), Json(std::forward<V>(v)));  // the index found no equal key
        return &o.back().second;
    }
    // A container's parent does not grow while it is open, so the pointer stays valid until its end.
    bool open(Json&& empty, bool object)
    {
        if (open_.size() == max_depth_) {
            error_ = "JSON nested more than " + std::to_string(max_depth_) + " levels deep (the limit)";
            return false;
        }
        open_.push_back(put(std::move(empty)));
        if (object) keys_.emplace_back();
        return true;
    }

    std::size_t max_depth_;
    Json root_;
    std::vector<Json*> open_;                                            // the open containers, outermost first
    std::vector<std::unordered_map<std::string, std::size_t>> keys_;   // per open object: key -> place
    std::string key_, error_;
};

// Parses text; any failure is io::Error("format", source). The parser is nlohmann's own, called as its
// sax_parse calls it: sax_parse itself picks the format at run time, so it also compiles the CBOR,
// MessagePack, UBJSON and BSON readers (52 kB of code in the pipeline, formats never read).
static_assert(NLOHMANN_JSON_VERSION_MAJOR == 3, "parallax::io::parse_json_text drives nlohmann 3's parser (detail::parser) directly");
inline Json parse_json_text(std::string_view text, std::string_view source, bool ignore_comments = false,
                            std::size_t max_depth = json_max_depth)
{
    JsonBuilder builder(max_depth);
    try {
        auto input = nlohmann::detail::input_adapter(text.data(), text.data() + text.size());
        nlohmann::detail::parser<Json, decltype(input)> parser(std::move(input), nullptr, /*allow_exceptions=*/true, ignore_comments);
        if (!parser.sax_parse(&builder, /*strict=*/true)) throw Error("format", source, builder.error());
    } catch (const nlohmann::json::exception& e) {
        throw Error("format", source, "invalid JSON: " + json_reason(e));
    }
    return std::move(builder.value());
}

// A short description of a value for messages. Containers are never printed: they may be huge.
inline std::string json_describe(const Json& j)
{
    switch (j.type()) {
        case Json::value_t::null: return "null";
        case Json::value_t::boolean: return std::string("a boolean (") + (j.get<bool>() ? "true" : "false") + ")";
        case Json::value_t::string: {
            const auto& s = j.get_ref<const std::string&>();
            return s.size() <= 40 ? "a string (\"" + s + "\")" : std::string("a string");
        }
        case Json::value_t::array: return "an array of " + std::to_string(j.size());
        case Json::value_t::object: return "an object";
        case Json::value_t::binary: return "binary data";
        default: return "a number (" + j.dump() + ")";  // a scalar: dump() is short and flat
    }
}

// The value as an Int, or io::Error("type", source, "<path>: expected ..."). 1e5 and 100.0 are
// integers; 1.5, 1e30 and -1 (for an unsigned type) are not. The range test compares with exact
// powers of two before converting, so no float-to-integer conversion can overflow.
template <class Int>
Int json_integer(const Json& j, std::string_view source, std::string_view path)
{
    static_assert(std::is_integral_v<Int> && !std::is_same_v<Int, bool>, "parallax::io::json_integer: an integer type");
    using Lim = std::numeric_limits<Int>;
    const std::string where(path.empty() ? "(top level)" : path);
    auto out_of_range = [&] {
        throw Error("type", source, where + ": expected an integer in [" + std::to_string(Lim::min()) + ", " + std::to_string(Lim::max()) +
                                        "], got " + json_describe(j));
    };
    if (j.is_number_unsigned()) {
        const std::uint64_t u = j.get<std::uint64_t>();
        if (u > static_cast<std::uint64_t>(Lim::max())) out_of_range();
        return static_cast<Int>(u);
    }
    if (j.is_number_integer()) {
        const std::int64_t s = j.get<std::int64_t>();
        if constexpr (Lim::is_signed) {
            if (s < static_cast<std::int64_t>(Lim::min()) || s > static_cast<std::int64_t>(Lim::max())) out_of_range();
        } else {
            if (s < 0 || static_cast<std::uint64_t>(s) > static_cast<std::uint64_t>(Lim::max())) out_of_range();
        }
        return static_cast<Int>(s);
    }
    if (!j.is_number_float()) throw Error("type", source, where + ": expected an integer, got " + json_describe(j));
    const double v = j.get<double>();
    if (!std::isfinite(v) || std::floor(v) != v) throw Error("type", source, where + ": expected an integer, got " + json_describe(j));
    const double top = std::ldexp(1.0, Lim::digits);  // 2^digits, exact: the first value past the range
    if (v >= top || v < (Lim::is_signed ? -top : 0.0)) out_of_range();
    return static_cast<Int>(v);
}

// The value as a finite floating-point F, or io::Error("type"): a double of 1e300 read into a float
// would otherwise be undefined behaviour, and a NaN size or focal length is never meant.
template <class F>
F json_number(const Json& j, std::string_view source, std::string_view path)
{
    static_assert(std::is_floating_point_v<F>, "parallax::io::json_number: a floating-point type");
    const std::string where(path.empty() ? "(top level)" : path);
    if (!j.is_number()) throw Error("type", source, where + ": expected a number, got " + json_describe(j));
    const double v = j.get<double>();
    if (!std::isfinite(v) || std::fabs(v) > static_cast<double>(std::numeric_limits<F>::max()))
        throw Error("type", source, where + ": " + j.dump() + " is out of range for a " + (sizeof(F) == 4 ? "float" : "double"));
    return static_cast<F>(v);
}

}  // namespace parallax::io::detail
