// parallax/io/safetensors.hpp: the safetensors format (Hugging Face), and nets to and from it.
//
// A file is an 8-byte little-endian header length N, N bytes of JSON {"name": {"dtype": "F32",
// "shape": [...], "data_offsets": [begin, end]}, "__metadata__": {str: str}}, then the raw
// little-endian data. The reader validates lengths, offsets, sizes, overlaps and holes. Nets are
// exported under their state_dict names with the PyTorch layout rule of docs/CONVENTIONS.md: a 4-D
// tensor is a conv kernel, OHWI here and OIHW in the file.
//   parallax::io::save_safetensors("encoder.safetensors", net);            // loads with torch's load_state_dict
//   auto report = parallax::io::load_safetensors("from_torch.safetensors", net);
#pragma once

#include "parallax/io/atomic_file.hpp"
#include "parallax/io/detail/json_input.hpp"
#include "parallax/io/error.hpp"
#include "parallax/io/read_file.hpp"
#include "parallax/io/serialize.hpp"
#include "parallax/layers/concepts.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace parallax::io {

static_assert(std::endian::native == std::endian::little,
              "parallax::io::safetensors: the format is little-endian and this build does not byte-swap");

// The reference implementation's bound on the header, which keeps a damaged length from allocating.
inline constexpr std::uint64_t safetensors_max_header = 100'000'000;

// Bytes per element for the dtypes of the format; 0 for names it does not define.
inline std::size_t safetensors_dtype_size(std::string_view d)
{
    if (d == "F64" || d == "I64" || d == "U64") return 8;
    if (d == "F32" || d == "I32" || d == "U32") return 4;
    if (d == "F16" || d == "BF16" || d == "I16" || d == "U16") return 2;
    if (d == "I8" || d == "U8" || d == "BOOL" || d == "F8_E4M3" || d == "F8_E5M2") return 1;
    return 0;
}

struct SafeTensor {
    std::string dtype;                // "F32", "F64", "I64", ...
    std::vector<std::uint64_t> shape;
    std::vector<std::byte> data;      // little-endian, row-major

    std::uint64_t numel() const
    {
        std::uint64_t n = 1;
        for (auto d : shape) n *= d;
        return n;
    }

    // The values converted to V (float, double or an integer type), from F32, F64, I64 or I32.
    template <class V>
    std::vector<V> values(std::string_view source = "safetensors", std::string_view name = "") const
    {
        std::vector<V> out(static_cast<std::size_t>(numel()));
        auto convert = [&](auto tag) {
            using S = decltype(tag);
            for (std::size_t i = 0; i < out.size(); ++i) {
                S s;
                std::memcpy(&s, data.data() + i * sizeof(S), sizeof(S));
                out[i] = static_cast<V>(s);
            }
        };
        if (dtype == "F32") convert(float{});
        else if (dtype == "F64") convert(double{});
        else if (dtype == "I64") convert(std::int64_t{});
        else if (dtype == "I32") convert(std::int32_t{});
        else throw Error("type", source, "tensor '" + std::string(name) + "' has dtype " + dtype + ", which cannot be converted to numbers here");
        return out;
    }

    template <class V>
    static SafeTensor from(std::vector<std::uint64_t> shape, const V* values, std::size_t n)
    {
        static_assert(std::is_same_v<V, float> || std::is_same_v<V, double> || std::is_same_v<V, std::int64_t> || std::is_same_v<V, std::int32_t>,
                      "parallax::io::SafeTensor::from: float, double, std::int64_t or std::int32_t values");
        SafeTensor t;
        t.dtype = std::is_same_v<V, float> ? "F32" : std::is_same_v<V, double> ? "F64" : std::is_same_v<V, std::int64_t> ? "I64" : "I32";
        t.shape = std::move(shape);
        PARALLAX_ASSERT(t.numel() == n, "parallax::io::SafeTensor::from: the shape does not match the number of values");
        t.data.resize(n * sizeof(V));
        if (n) std::memcpy(t.data.data(), values, n * sizeof(V));
        return t;
    }
};

struct SafeTensors {
    std::map<std::string, std::string> metadata;
    std::map<std::string, SafeTensor, std::less<>> tensors;
};

inline SafeTensors parse_safetensors(std::span<const char> file, std::string_view src)
{
    const std::uint64_t n = file.size();
    if (n < 8) throw Error("truncated", src, "the file ends inside the 8-byte header length (" + std::to_string(n) + " bytes)");
    std::uint64_t header_len;
    std::memcpy(&header_len, file.data(), 8);
    if (header_len > safetensors_max_header) throw Error("format", src, "implausible header length " + std::to_string(header_len));
    if (header_len > n - 8) throw Error("truncated", src, "the header claims " + std::to_string(header_len) + " bytes, the file has " + std::to_string(n - 8) + " after the length");
    const std::string_view text(file.data() + 8, static_cast<std::size_t>(header_len));
    if (text.empty() || text.front() != '{') throw Error("format", src, "the header is not a JSON object");
    const Json header = detail::parse_json_text(text, src);  // bounded depth, errors name the file
    if (!header.is_object()) throw Error("format", src, "the header is not a JSON object");
    const std::uint64_t data_size = n - 8 - header_len;
    const char* data = file.data() + 8 + header_len;

    SafeTensors out;
    struct Span { std::uint64_t begin, end; const std::string* name; };
    std::vector<Span> spans;
    for (auto it = header.begin(); it != header.end(); ++it) {
        const std::string& name = it.key();
        const auto& e = it.value();
        if (name == "__metadata__") {
            if (!e.is_object()) throw Error("format", src, "__metadata__ must be an object of strings");
            for (auto m = e.begin(); m != e.end(); ++m) {
                if (!m.value().is_string()) throw Error("format", src, "__metadata__." + m.key() + " must be a string");
                out.metadata[m.key()] = m.value().get<std::string>();
            }
            continue;
        }
        if (!e.is_object() || !e.contains("dtype") || !e.contains("shape") || !e.contains("data_offsets"))
            throw Error("format", src, "tensor '" + name + "' needs dtype, shape and data_offsets");
        SafeTensor t;
        if (!e["dtype"].is_string()) throw Error("format", src, "tensor '" + name + "': dtype must be a string");
        t.dtype = e["dtype"].get<std::string>();
        const std::size_t esize = safetensors_dtype_size(t.dtype);
        if (esize == 0) throw Error("format", src, "tensor '" + name + "' has unknown dtype '" + t.dtype + "'");
        if (!e["shape"].is_array() || e["shape"].size() > 16) throw Error("format", src, "tensor '" + name + "': shape must be an array of at most 16 sizes");
        std::uint64_t numel = 1;
        for (const auto& d : e["shape"]) {
            t.shape.push_back(detail::json_integer<std::uint64_t>(d, src, "tensor '" + name + "': shape entry"));
            if (t.shape.back() != 0 && numel > n / t.shape.back()) throw Error("format", src, "tensor '" + name + "' has an implausible shape");
            numel *= t.shape.back();
        }
        const auto& off = e["data_offsets"];
        if (!off.is_array() || off.size() != 2) throw Error("format", src, "tensor '" + name + "': data_offsets must be [begin, end]");
        const std::uint64_t begin = detail::json_integer<std::uint64_t>(off[0], src, "tensor '" + name + "': data_offsets[0]"),
                            end = detail::json_integer<std::uint64_t>(off[1], src, "tensor '" + name + "': data_offsets[1]");
        if (begin > end) throw Error("format", src, "tensor '" + name + "' has data_offsets with begin > end");
        if (end - begin != numel * esize)
            throw Error("format", src, "tensor '" + name + "' has " + std::to_string(end - begin) + " bytes of data, its shape and dtype need " + std::to_string(numel * esize));
        if (end > data_size)
            throw Error("truncated", src, "tensor '" + name + "' ends at data byte " + std::to_string(end) + ", the file has " + std::to_string(data_size));
        t.data.resize(static_cast<std::size_t>(end - begin));
        if (end > begin) std::memcpy(t.data.data(), data + begin, static_cast<std::size_t>(end - begin));
        auto [pos, fresh] = out.tensors.emplace(name, std::move(t));
        (void)fresh;  // the parser keeps one entry per key
        spans.push_back({begin, end, &pos->first});
    }
    // The tensors must tile the data exactly: an overlap aliases two tensors, a hole hides bytes.
    std::sort(spans.begin(), spans.end(), [](const Span& a, const Span& b) { return a.begin != b.begin ? a.begin < b.begin : a.end < b.end; });
    std::uint64_t at = 0;
    for (std::size_t i = 0; i < spans.size(); ++i) {
        if (spans[i].begin < at) throw Error("format", src, "tensors '" + *spans[i - 1].name + "' and '" + *spans[i].name + "' overlap");
        if (spans[i].begin > at) throw Error("format", src, "data bytes " + std::to_string(at) + " to " + std::to_string(spans[i].begin) + " belong to no tensor");
        at = spans[i].end;
    }
    if (at != data_size) throw Error("format", src, "the file has " + std::to_string(data_size - at) + " bytes after the last tensor");
    return out;
}

inline SafeTensors read_safetensors(const std::filesystem::path& path)
{
    const auto file = read_file(path);
    return parse_safetensors(std::span<const char>(file.data(), file.size()), path.string());
}

// Data is laid out in name order; the header is padded with spaces to a multiple of 8 bytes, as the
// reference writer does, so every tensor starts 8-byte aligned.
inline void write_safetensors(const std::filesystem::path& path, const SafeTensors& st)
{
    Json header = Json::object();
    if (!st.metadata.empty()) header["__metadata__"] = st.metadata;
    std::uint64_t offset = 0;
    for (const auto& [name, t] : st.tensors) {
        const std::size_t esize = safetensors_dtype_size(t.dtype);
        if (esize == 0) throw Error("type", path.string(), "tensor '" + name + "' has unknown dtype '" + t.dtype + "'");
        if (name == "__metadata__") throw Error("format", path.string(), "'__metadata__' is reserved and cannot name a tensor");
        if (t.numel() * esize != t.data.size())
            throw Error("shape", path.string(), "tensor '" + name + "' holds " + std::to_string(t.data.size()) + " bytes, its shape and dtype need " + std::to_string(t.numel() * esize));
        header[name] = {{"dtype", t.dtype}, {"shape", t.shape}, {"data_offsets", {offset, offset + t.data.size()}}};
        offset += t.data.size();
    }
    std::string text = header.dump();
    text.append((8 - text.size() % 8) % 8, ' ');
    write_file_atomic(path, [&](std::ostream& os) {
        const std::uint64_t len = text.size();
        os.write(reinterpret_cast<const char*>(&len), 8);
        os.write(text.data(), static_cast<std::streamsize>(text.size()));
        for (const auto& [name, t] : st.tensors) os.write(reinterpret_cast<const char*>(t.data.data()), static_cast<std::streamsize>(t.data.size()));
    });
}

// ---- nets, under their state_dict names ------------------------------------------------------

namespace detail {

// (O, KH, KW, I) here <-> (O, I, KH, KW) in PyTorch. `to_torch` picks the direction.
template <class V>
void permute_conv(const V* in, V* out, const std::vector<std::uint64_t>& ohwi, bool to_torch)
{
    const std::size_t O = ohwi[0], KH = ohwi[1], KW = ohwi[2], I = ohwi[3];
    for (std::size_t o = 0; o < O; ++o)
        for (std::size_t h = 0; h < KH; ++h)
            for (std::size_t w = 0; w < KW; ++w)
                for (std::size_t i = 0; i < I; ++i) {
                    const std::size_t a = ((o * KH + h) * KW + w) * I + i;  // OHWI
                    const std::size_t b = ((o * I + i) * KH + h) * KW + w;  // OIHW
                    if (to_torch) out[b] = in[a];
                    else out[a] = in[b];
                }
}

inline std::vector<std::uint64_t> torch_shape(std::vector<std::uint64_t> dims)
{
    if (dims.size() == 4) return {dims[0], dims[3], dims[1], dims[2]};
    return dims;
}

inline std::string name_list(const std::vector<std::string>& names)
{
    std::string s;
    for (const auto& n : names) s += (s.empty() ? "'" : ", '") + n + "'";
    return s;
}

}  // namespace detail

// Every parameter and buffer of a net, as PyTorch would hold them (4-D kernels permuted to OIHW).
inline SafeTensors to_safetensors(const std::vector<TensorRef>& refs, std::map<std::string, std::string> metadata = {})
{
    SafeTensors st;
    st.metadata = std::move(metadata);
    for (const auto& t : refs) {
        auto add = [&](auto tag) {
            using V = decltype(tag);
            const V* values = reinterpret_cast<const V*>(t.data);
            std::vector<V> buf(values, values + t.bytes / sizeof(V));
            if (t.dims.size() == 4) detail::permute_conv(values, buf.data(), t.dims, true);
            const bool fresh = st.tensors.emplace(t.name, SafeTensor::from<V>(detail::torch_shape(t.dims), buf.data(), buf.size())).second;
            PARALLAX_ASSERT(fresh, "parallax::io::to_safetensors: two tensors of the model share a name");
        };
        PARALLAX_ASSERT(t.dtype <= 1, "parallax::io::to_safetensors: only float and double tensors are exported");
        if (t.dtype == 0) add(float{});
        else add(double{});
    }
    return st;
}
template <ParameterHolder Model>
SafeTensors to_safetensors(Model& model, std::map<std::string, std::string> metadata = {})
{
    return to_safetensors(state_refs(model), std::move(metadata));
}

template <class Model>
void save_safetensors(const std::filesystem::path& path, Model& model, std::map<std::string, std::string> metadata = {})
{
    write_safetensors(path, to_safetensors(model, std::move(metadata)));
}

struct ImportReport {
    std::vector<std::string> loaded, missing, unexpected;
    bool complete() const noexcept { return missing.empty() && unexpected.empty(); }
};

// Copies tensors into the model by state_dict name; F32 and F64 convert to the model's type. A
// tensor of the wrong shape or a non-float dtype is always an error ("shape", "type"), as in
// torch's load_state_dict; missing and unexpected names are errors only when strict. Everything is
// checked before anything is written.
inline ImportReport from_safetensors(const std::vector<TensorRef>& refs, const SafeTensors& st, std::string_view src, bool strict = true)
{
    ImportReport rep;
    std::vector<std::string> wrong_shape, wrong_type;
    for (const auto& t : refs) {
        const auto it = st.tensors.find(t.name);
        if (it == st.tensors.end()) {
            rep.missing.push_back(t.name);
            continue;
        }
        const auto want = detail::torch_shape(t.dims);
        if (it->second.shape != want)
            wrong_shape.push_back("'" + t.name + "' is " + detail::shape_text(it->second.shape) + " in the file, " + detail::shape_text(want) + " in the model");
        else if (it->second.dtype != "F32" && it->second.dtype != "F64")
            wrong_type.push_back("'" + t.name + "' is " + it->second.dtype + ", the model needs F32 or F64");
        else
            rep.loaded.push_back(t.name);
    }
    std::map<std::string_view, int, std::less<>> model_names;
    for (const auto& t : refs) model_names.emplace(t.name, 1);
    for (const auto& [name, t] : st.tensors)
        if (!model_names.count(name)) rep.unexpected.push_back(name);
    auto joined = [](const std::vector<std::string>& v) {
        std::string r;
        for (const auto& m : v) r += (r.empty() ? "" : "; ") + m;
        return r;
    };
    if (!wrong_shape.empty()) throw Error("shape", src, "tensors that do not fit the model: " + joined(wrong_shape));
    if (!wrong_type.empty()) throw Error("type", src, "tensors of an unusable dtype: " + joined(wrong_type));
    if (strict && !rep.missing.empty()) throw Error("missing", src, "the model's tensors " + detail::name_list(rep.missing) + " are not in the file");
    if (strict && !rep.unexpected.empty()) throw Error("unexpected", src, "the file's tensors " + detail::name_list(rep.unexpected) + " are not in the model");

    for (const auto& t : refs) {
        const auto it = st.tensors.find(t.name);
        if (it == st.tensors.end()) continue;
        auto put = [&](auto tag) {
            using V = decltype(tag);
            const std::vector<V> v = it->second.template values<V>(src, t.name);
            V* out = reinterpret_cast<V*>(t.data);
            if (t.dims.size() == 4) detail::permute_conv(v.data(), out, t.dims, false);
            else std::copy(v.begin(), v.end(), out);
        };
        PARALLAX_ASSERT(t.dtype <= 1, "parallax::io::from_safetensors: only float and double tensors are imported");
        if (t.dtype == 0) put(float{});
        else put(double{});
    }
    return rep;
}
template <ParameterHolder Model>
ImportReport from_safetensors(Model& model, const SafeTensors& st, std::string_view src, bool strict = true)
{
    return from_safetensors(state_refs(model), st, src, strict);
}

template <class Model>
ImportReport load_safetensors(const std::filesystem::path& path, Model& model, bool strict = true)
{
    return from_safetensors(model, read_safetensors(path), path.string(), strict);
}

}  // namespace parallax::io
