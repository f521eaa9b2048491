// parallax/io/json_config.hpp: typed run-time configs from JSON files, embedded defaults and the command line.
//
// A config is a plain struct with defaults that declares its fields once, in a visitor
//   template <class V> void fields(V& v) { v("lr", lr); v("steps", steps); v("optim", optim); }
// which serves reading (unknown keys and wrong types are errors naming the dotted path), writing the
// effective config back, and `--optim.lr=1e-4` / `--steps 100` overrides. Missing keys keep defaults.
//   auto cfg = parallax::io::config_from_string<TrainConfig>(embedded_defaults);
//   parallax::io::apply_command_line(cfg, argc, argv);   // handles --config FILE and --key=value
#pragma once

#include "parallax/config.hpp"
#include "parallax/io/atomic_file.hpp"
#include "parallax/io/detail/json_input.hpp"
#include "parallax/io/error.hpp"
#include "parallax/io/read_file.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace parallax::io {

namespace detail {
struct ProbeVisitor {
    template <class M>
    void operator()(std::string_view, M&) {}
};
}  // namespace detail

template <class T>
concept ConfigStruct = std::is_class_v<T> && requires(T& t, detail::ProbeVisitor& v) { t.fields(v); };

namespace detail {

template <class T> struct is_std_vector : std::false_type {};
template <class T, class A> struct is_std_vector<std::vector<T, A>> : std::true_type {};
template <class T> struct is_std_array : std::false_type {};
template <class T, std::size_t N> struct is_std_array<std::array<T, N>> : std::true_type {};

template <class M>
constexpr bool is_config_value()
{
    if constexpr (std::is_same_v<M, bool> || std::is_arithmetic_v<M> || std::is_same_v<M, std::string> ||
                  std::is_same_v<M, std::filesystem::path> || ConfigStruct<M>)
        return true;
    else if constexpr (is_std_vector<M>::value || is_std_array<M>::value)
        return is_config_value<typename M::value_type>();
    else
        return false;
}

inline std::string join_path(std::string_view prefix, std::string_view name)
{
    return prefix.empty() ? std::string(name) : std::string(prefix) + "." + std::string(name);
}

[[noreturn]] inline void type_error(std::string_view source, std::string_view path, std::string_view expected, const Json& got)
{
    throw Error("type", source, std::string(path.empty() ? "(top level)" : path) + ": expected " + std::string(expected) + ", got " + json_describe(got));
}

// Levenshtein distance, for "did you mean" on unknown keys (keys are short, so O(n*m) is nothing).
inline std::size_t edit_distance(std::string_view a, std::string_view b)
{
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diag = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
            diag = up;
        }
    }
    return row[b.size()];
}

template <class Cfg>
std::vector<std::string> field_names(Cfg& cfg)
{
    std::vector<std::string> names;
    auto collect = [&](std::string_view name, auto&) {
        PARALLAX_ASSERT(std::find(names.begin(), names.end(), name) == names.end(),
                        "parallax::io::json_config: a config struct declares the same field name twice");
        names.emplace_back(name);
    };
    cfg.fields(collect);
    return names;
}

[[noreturn]] inline void unknown_key(std::string_view source, std::string_view prefix, std::string_view key, const std::vector<std::string>& known)
{
    std::string msg = "unknown key '" + join_path(prefix, key) + "'";
    std::string best;
    std::size_t best_d = 3;  // suggest only near misses
    for (const auto& k : known)
        if (const auto d = edit_distance(key, k); d < best_d) best_d = d, best = k;
    if (!best.empty()) msg += " (did you mean '" + join_path(prefix, best) + "'?)";
    else {
        msg += "; known keys here:";
        for (const auto& k : known) msg += " " + k;
    }
    throw Error("unknown_key", source, msg);
}

template <class M>
void read_value(const Json& j, M& out, std::string_view path, std::string_view source);

template <class Cfg>
void read_struct(const Json& j, Cfg& cfg, std::string_view path, std::string_view source)
{
    if (!j.is_object()) type_error(source, path, "an object", j);
    const auto known = field_names(cfg);
    for (auto it = j.begin(); it != j.end(); ++it)
        if (std::find(known.begin(), known.end(), it.key()) == known.end()) unknown_key(source, path, it.key(), known);
    auto read_field = [&](std::string_view name, auto& member) {
        static_assert(is_config_value<std::remove_cvref_t<decltype(member)>>(),
                      "parallax::io::json_config: a config field must be bool, a number, std::string, std::filesystem::path, "
                      "a struct with fields(), or a std::vector/std::array of those");
        const auto it = j.find(std::string(name));
        if (it != j.end()) read_value(*it, member, join_path(path, name), source);
    };
    cfg.fields(read_field);
}

template <class M>
void read_value(const Json& j, M& out, std::string_view path, std::string_view source)
{
    if constexpr (ConfigStruct<M>) {
        read_struct(j, out, path, source);
    } else if constexpr (std::is_same_v<M, bool>) {
        if (!j.is_boolean()) type_error(source, path, "a boolean", j);
        out = j.get<bool>();
    } else if constexpr (std::is_integral_v<M>) {
        out = json_integer<M>(j, source, path);
    } else if constexpr (std::is_floating_point_v<M>) {
        out = json_number<M>(j, source, path);
    } else if constexpr (std::is_same_v<M, std::string>) {
        if (!j.is_string()) type_error(source, path, "a string", j);
        out = j.get<std::string>();
    } else if constexpr (std::is_same_v<M, std::filesystem::path>) {
        if (!j.is_string()) type_error(source, path, "a path string", j);
        out = j.get<std::string>();
    } else if constexpr (is_std_vector<M>::value) {
        if (!j.is_array()) type_error(source, path, "an array", j);
        M v(j.size());
        for (std::size_t i = 0; i < j.size(); ++i) read_value(j[i], v[i], std::string(path) + "[" + std::to_string(i) + "]", source);
        out = std::move(v);
    } else if constexpr (is_std_array<M>::value) {
        if (!j.is_array()) type_error(source, path, "an array of " + std::to_string(std::tuple_size_v<M>) + " elements", j);
        if (j.size() != std::tuple_size_v<M>)
            throw Error("type", source, std::string(path) + ": expected an array of " + std::to_string(std::tuple_size_v<M>) +
                                            " elements, got " + std::to_string(j.size()));
        M v = out;
        for (std::size_t i = 0; i < v.size(); ++i) read_value(j[i], v[i], std::string(path) + "[" + std::to_string(i) + "]", source);
        out = v;
    } else {
        static_assert(is_config_value<M>(), "parallax::io::json_config: unsupported config field type");
    }
}

// The shortest decimal that reads back as the same float: 3e-4f is written "0.0003", not 0.0003000000142.
inline Json float_json(float f)
{
    if (!std::isfinite(f)) return Json(static_cast<double>(f));
    char buf[32];
    for (int prec = 6; prec <= 9; ++prec) {
        std::snprintf(buf, sizeof buf, "%.*g", prec, static_cast<double>(f));
        if (std::strtof(buf, nullptr) == f) break;
    }
    return Json(std::strtod(buf, nullptr));
}

template <class M>
Json write_value(const M& m)
{
    if constexpr (ConfigStruct<M>) {
        Json j = Json::object();
        auto write_field = [&](std::string_view name, auto& member) { j[std::string(name)] = write_value(member); };
        const_cast<M&>(m).fields(write_field);  // fields() is one declaration for reading and writing; writing does not mutate
        return j;
    } else if constexpr (std::is_same_v<M, float>) {
        return float_json(m);
    } else if constexpr (std::is_same_v<M, std::filesystem::path>) {
        return Json(m.string());
    } else if constexpr (is_std_vector<M>::value || is_std_array<M>::value) {
        Json j = Json::array();
        for (const auto& x : m) j.push_back(write_value(x));
        return j;
    } else {
        return Json(m);
    }
}

// Finds the field at a dotted path and hands it to `on_leaf(member, path)`.
template <class Cfg, class OnLeaf>
void find_field(Cfg& cfg, std::string_view key, std::string_view prefix, std::string_view source, OnLeaf&& on_leaf)
{
    const auto dot = key.find('.');
    const std::string_view head = key.substr(0, dot);
    bool found = false;
    auto visit = [&](std::string_view name, auto& member) {
        using M = std::remove_cvref_t<decltype(member)>;
        if (found || name != head) return;
        found = true;
        if (dot == std::string_view::npos) on_leaf(member, join_path(prefix, name));
        else if constexpr (ConfigStruct<M>) find_field(member, key.substr(dot + 1), join_path(prefix, name), source, on_leaf);
        else throw Error("unknown_key", source, "unknown key '" + join_path(prefix, key) + "' ('" + join_path(prefix, name) + "' has no fields)");
    };
    cfg.fields(visit);
    if (!found) unknown_key(source, prefix, head, field_names(cfg));
}

}  // namespace detail

// ---- the public interface ------------------------------------------------------------------

template <ConfigStruct Cfg>
Json to_json(const Cfg& cfg)
{
    return detail::write_value(cfg);
}

// Applies a JSON object on top of cfg: present keys replace values, missing ones keep theirs.
template <ConfigStruct Cfg>
void apply_json(Cfg& cfg, const Json& j, std::string_view source)
{
    detail::read_value(j, cfg, "", source);
}

// A JSON document from text (comments allowed, as in configs); any failure is io::Error("format")
// naming `source`. The one way parallax reads JSON it did not just build, its own logs included.
inline Json parse_json(std::string_view text, std::string_view source)
{
    return detail::parse_json_text(text, source, /*ignore_comments=*/true);
}

// A whole JSON document from a file (a run's results, a manifest), errors naming the file.
inline Json read_json(const std::filesystem::path& path)
{
    const auto bytes = read_file(path, std::uint64_t{1} << 28);
    return parse_json(std::string_view(bytes.data(), bytes.size()), path.string());
}

template <ConfigStruct Cfg>
void apply_json_text(Cfg& cfg, std::string_view text, std::string_view source)
{
    apply_json(cfg, parse_json(text, source), source);
}

// Defaults of the struct, then the JSON text (an embedded default config).
template <ConfigStruct Cfg>
Cfg config_from_string(std::string_view text, std::string_view source = "embedded config")
{
    Cfg cfg{};
    apply_json_text(cfg, text, source);
    return cfg;
}

template <ConfigStruct Cfg>
void load_config(Cfg& cfg, const std::filesystem::path& path)
{
    const auto bytes = read_file(path, std::uint64_t{1} << 26);
    apply_json_text(cfg, std::string_view(bytes.data(), bytes.size()), path.string());
}
template <ConfigStruct Cfg>
Cfg load_config(const std::filesystem::path& path)
{
    Cfg cfg{};
    load_config(cfg, path);
    return cfg;
}

// The effective config, pretty-printed, written atomically (a run directory's record of itself).
template <ConfigStruct Cfg>
void save_config(const Cfg& cfg, const std::filesystem::path& path)
{
    write_file_atomic(path, to_json(cfg).dump(2) + "\n");
}

// One override "optim.lr" = "1e-4". The text is JSON for numbers, booleans and arrays, and taken
// verbatim for string and path fields (so `--name run1` needs no quotes).
template <ConfigStruct Cfg>
void apply_override(Cfg& cfg, std::string_view key, std::string_view value, std::string_view source = "command line")
{
    detail::find_field(cfg, key, "", source, [&](auto& member, const std::string& path) {
        using M = std::remove_cvref_t<decltype(member)>;
        Json j;
        if constexpr (std::is_same_v<M, std::string> || std::is_same_v<M, std::filesystem::path>) {
            // Taken verbatim, so checked as the parser would have: a config must be writable as JSON.
            if (!detail::is_utf8(value)) throw Error("type", source, path + ": the value is not valid UTF-8");
            j = std::string(value);
        } else {
            try {
                j = parse_json(value, source);
            } catch (const Error&) {
                j = std::string(value);  // so the error says "got a string (...)"
            }
        }
        detail::read_value(j, member, path, source);
    });
}

namespace detail {

template <class M>
constexpr const char* type_name()
{
    if constexpr (std::is_same_v<M, bool>) return "bool";
    else if constexpr (std::is_integral_v<M>) return "integer";
    else if constexpr (std::is_floating_point_v<M>) return "number";
    else if constexpr (std::is_same_v<M, std::string>) return "string";
    else if constexpr (std::is_same_v<M, std::filesystem::path>) return "path";
    else return "array";
}

template <class Cfg>
void collect_options(Cfg& cfg, std::string_view prefix, std::vector<std::pair<std::string, std::string>>& out)
{
    auto visit = [&](std::string_view name, auto& member) {
        using M = std::remove_cvref_t<decltype(member)>;
        const std::string key = join_path(prefix, name);
        if constexpr (ConfigStruct<M>) {
            collect_options(member, key, out);
        } else {
            const Json j = write_value(member);
            // Strings as the command line takes them (verbatim); everything else as JSON.
            std::string v = j.is_string() ? j.get<std::string>() : j.dump();
            if (j.is_string() && v.empty()) v = "\"\"";
            out.emplace_back("--" + key + "=" + v, type_name<M>());
        }
    };
    cfg.fields(visit);
}

}  // namespace detail

// Every leaf option with its current value ("  --agent.lr=0.0003   (number)"), one per line, in
// declaration order: the body of a program's --help, made from the same fields() as the parser.
template <ConfigStruct Cfg>
std::string options_help(const Cfg& cfg)
{
    std::vector<std::pair<std::string, std::string>> opts;
    detail::collect_options(const_cast<Cfg&>(cfg), "", opts);  // fields() is one declaration for reading and writing; this only reads
    std::size_t width = 0;
    for (const auto& [o, t] : opts) width = std::max(width, o.size());
    width = std::min<std::size_t>(width, 48);
    std::string text;
    for (const auto& [o, t] : opts) text += "  " + o + std::string(o.size() < width ? width - o.size() : 0, ' ') + "  (" + t + ")\n";
    return text;
}

// A rule of a config's validate() step ("steps" must be > 0): io::Error("value", source, "<key>: <rule>").
// Programs validate right after parsing, before they write anything, so a bad value never leaves a
// half-made output folder (or a SIGFPE from an interval of 0) behind.
inline void check_config(bool ok, std::string_view key, std::string_view rule, std::string_view source = "config")
{
    if (!ok) throw Error("value", source, std::string(key) + " " + std::string(rule));
}

struct CommandLine {
    std::vector<std::string> positional;  // arguments that are not options, and everything after "--"
    bool help = false;                    // "--help" or "-h" was given: print options_help(cfg) and stop
};

// Parses argv[1..]: "--config FILE" (applied first, wherever it appears), then "--key=value" (a '-'
// in a key reads as '_'),
// "--key value" and, for booleans, "--key" alone or "--key true|false", in order. Keys are checked against the schema;
// "config" is therefore reserved: a config struct must not have a top-level field of that name.
template <ConfigStruct Cfg>
CommandLine apply_command_line(Cfg& cfg, int argc, const char* const* argv)
{
    std::vector<std::string_view> args(argv + (argc > 0 ? 1 : 0), argv + (argc > 0 ? argc : 0));
    CommandLine out;
    std::vector<std::pair<std::string, std::string>> overrides;
    std::vector<std::string> config_files;
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string_view a = args[i];
        if (a == "--") {
            out.positional.insert(out.positional.end(), args.begin() + static_cast<std::ptrdiff_t>(i) + 1, args.end());
            break;
        }
        if (a == "--help" || a == "-h") {
            out.help = true;
            continue;
        }
        if (a.size() < 3 || a.substr(0, 2) != "--") {
            out.positional.emplace_back(a);
            continue;
        }
        const std::string_view body = a.substr(2);
        const auto eq = body.find('=');
        std::string key(body.substr(0, eq));
        std::replace(key.begin(), key.end(), '-', '_');  // --time-budget is --time_budget, as most command lines accept
        std::string value;
        if (eq != std::string_view::npos) {
            value = std::string(body.substr(eq + 1));
        } else {
            bool is_bool = false;
            if (key != "config")
                detail::find_field(cfg, key, "", "command line", [&](auto& member, const std::string&) {
                    is_bool = std::is_same_v<std::remove_cvref_t<decltype(member)>, bool>;
                });
            // A bool takes the next word only if it is a boolean: "--render data_dir" sets render.
            const bool next_is_bool = i + 1 < args.size() && (args[i + 1] == "true" || args[i + 1] == "false");
            if (is_bool && !next_is_bool) value = "true";
            else if (i + 1 < args.size()) value = std::string(args[++i]);
            else throw Error("format", "command line", "option '--" + key + "' needs a value");
        }
        if (key == "config") config_files.push_back(std::move(value));
        else overrides.emplace_back(std::move(key), std::move(value));
    }
    for (const auto& f : config_files) load_config(cfg, f);
    for (const auto& [k, v] : overrides) apply_override(cfg, k, v);
    return out;
}

}  // namespace parallax::io
