// parallax/io/serialize.hpp: a layer's parameters and buffers to and from a binary stream.
//
// Each tensor is written as (name, dtype, rank, dims, data), found again by name and checked by
// shape on load, so a reordered or renamed layer is an error, never a silent mix-up. Checkpoints
// (io/checkpoint.hpp) wrap this record stream with a header, metadata and a checksum.
//   std::stringstream s; parallax::io::save_state(net, s); parallax::io::load_state(other, s, "memory");
#pragma once

#include "parallax/autodiff/param.hpp"
#include "parallax/io/error.hpp"
#include "parallax/layers/concepts.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <istream>
#include <map>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

namespace parallax::io {

// One tensor, as stored: the dims of one sample (a Param's shape, a buffer's shape).
struct Record {
    std::string name;
    std::uint8_t dtype = 0;  // 0 = float32, 1 = float64, 2 = uint64 (optimizer step counters)
    std::vector<std::uint64_t> dims;
    std::vector<char> bytes;
};

template <class T>
constexpr std::uint8_t dtype_code()
{
    static_assert(std::is_same_v<T, float> || std::is_same_v<T, double> || std::is_same_v<T, std::uint64_t>,
                  "parallax::io: only float, double and std::uint64_t tensors are stored");
    return std::is_same_v<T, float> ? 0 : std::is_same_v<T, double> ? 1 : 2;
}

// Bytes per element of a dtype code; 0 for codes this build does not know.
constexpr std::size_t dtype_size(std::uint8_t code) { return code == 0 ? 4 : (code == 1 || code == 2) ? 8 : 0; }

namespace detail {
template <class V>
void put(std::ostream& os, const V& v) { os.write(reinterpret_cast<const char*>(&v), sizeof(V)); }
template <class V>
V get(std::istream& is, std::string_view source)
{
    V v{};
    if (!is.read(reinterpret_cast<char*>(&v), sizeof(V))) throw Error("truncated", source, "the data ends inside a tensor record");
    return v;
}

template <class X>
auto& tensor_of(X& x)
{
    if constexpr (is_param<std::remove_cvref_t<X>>::value) return x.value;
    else return x;
}
}  // namespace detail

// One parameter or buffer of a layer, in place. Every writer and loader of io/ works from these, so a
// net's visit functions are instantiated once per net (state_refs), not once per format and direction.
struct TensorRef {
    std::string name;
    std::uint8_t dtype = 0;  // dtype_code
    std::vector<std::uint64_t> dims;
    std::byte* data = nullptr;
    std::size_t bytes = 0;
};

namespace detail {
// Out of line: the visitor below is instantiated once per tensor type of the net, and only this call is in it.
inline void add_ref(std::vector<TensorRef>& out, std::string_view name, std::uint8_t dtype, const std::size_t* dims, std::size_t rank,
                    void* data, std::size_t bytes)
{
    out.push_back({std::string(name), dtype, std::vector<std::uint64_t>(dims, dims + rank), static_cast<std::byte*>(data), bytes});
}
}  // namespace detail

// Every parameter, then every buffer (names of buffers are unique by construction).
template <ParameterHolder L>
std::vector<TensorRef> state_refs(L& layer)
{
    std::vector<TensorRef> out;
    auto add = [&](std::string_view name, auto& x) {
        auto& t = detail::tensor_of(x);
        using Tn = std::remove_cvref_t<decltype(t)>;
        using T = typename Tn::value_type;
        detail::add_ref(out, name, dtype_code<T>(), Tn::shape::dims.data(), Tn::shape::rank, t.data(), t.size() * sizeof(T));
    };
    layer.visit_parameters(add);
    parallax::visit_buffers(layer, add);
    return out;
}

namespace detail {
// "(2, 3)": a shape as every io/ error message prints it.
inline std::string shape_text(const std::vector<std::uint64_t>& dims)
{
    std::string s = "(";
    for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
    return s + ")";
}
}  // namespace detail

// The tensors' values, as records.
inline std::vector<Record> collect_state(const std::vector<TensorRef>& refs)
{
    std::vector<Record> out;
    out.reserve(refs.size());
    for (const auto& t : refs) {
        Record& r = out.emplace_back();
        r.name = t.name;
        r.dtype = t.dtype;
        r.dims = t.dims;
        r.bytes.resize(t.bytes);
        if (t.bytes) std::memcpy(r.bytes.data(), t.data, t.bytes);
    }
    return out;
}
template <ParameterHolder L>
std::vector<Record> collect_state(L& layer)
{
    return collect_state(state_refs(layer));
}

// Puts records back by name; every tensor must be found with its exact shape, and all are checked
// before any is written.
inline void restore_state(const std::vector<TensorRef>& refs, const std::vector<Record>& records, std::string_view source)
{
    std::map<std::string, const Record*, std::less<>> by_name;
    for (const auto& r : records) by_name[r.name] = &r;
    std::vector<const Record*> found;
    for (const auto& t : refs) {
        auto it = by_name.find(t.name);
        if (it == by_name.end()) throw Error("missing", source, "no tensor named '" + t.name + "'");
        const Record& r = *it->second;
        if (r.dims != t.dims || r.dtype != t.dtype || r.bytes.size() != t.bytes)
            throw Error("shape", source, "tensor '" + t.name + "' has shape " + detail::shape_text(r.dims) + " dtype " + std::to_string(r.dtype) +
                                             ", the layer expects " + detail::shape_text(t.dims) + " dtype " + std::to_string(t.dtype));
        found.push_back(&r);
    }
    for (std::size_t i = 0; i < refs.size(); ++i)
        if (refs[i].bytes) std::memcpy(refs[i].data, found[i]->bytes.data(), refs[i].bytes);
}
template <ParameterHolder L>
void restore_state(L& layer, const std::vector<Record>& records, std::string_view source)
{
    restore_state(state_refs(layer), records, source);
}

inline void write_records(std::ostream& os, const std::vector<Record>& records)
{
    detail::put<std::uint64_t>(os, records.size());
    for (const auto& r : records) {
        detail::put<std::uint32_t>(os, static_cast<std::uint32_t>(r.name.size()));
        os.write(r.name.data(), static_cast<std::streamsize>(r.name.size()));
        detail::put<std::uint8_t>(os, r.dtype);
        detail::put<std::uint32_t>(os, static_cast<std::uint32_t>(r.dims.size()));
        for (auto d : r.dims) detail::put<std::uint64_t>(os, d);
        detail::put<std::uint64_t>(os, r.bytes.size());
        os.write(r.bytes.data(), static_cast<std::streamsize>(r.bytes.size()));
    }
}

// Reads what write_records wrote; `limit` bounds every length so damaged data cannot make it allocate wildly.
inline std::vector<Record> read_records(std::istream& is, std::string_view source, std::uint64_t limit = std::uint64_t{1} << 34)
{
    const auto n = detail::get<std::uint64_t>(is, source);
    if (n > (1u << 24)) throw Error("format", source, "implausible tensor count " + std::to_string(n));
    std::vector<Record> out;
    out.reserve(static_cast<std::size_t>(std::min<std::uint64_t>(n, 4096)));  // a damaged count must not allocate up front
    for (std::uint64_t i = 0; i < n; ++i) {
        Record& r = out.emplace_back();
        const auto len = detail::get<std::uint32_t>(is, source);
        if (len > 4096) throw Error("format", source, "implausible tensor name length " + std::to_string(len));
        r.name.resize(len);
        if (!is.read(r.name.data(), len)) throw Error("truncated", source, "the data ends inside a tensor name");
        r.dtype = detail::get<std::uint8_t>(is, source);
        if (dtype_size(r.dtype) == 0) throw Error("format", source, "tensor '" + r.name + "' has unknown dtype " + std::to_string(r.dtype));
        const auto rank = detail::get<std::uint32_t>(is, source);
        if (rank > 8) throw Error("format", source, "tensor '" + r.name + "' has implausible rank " + std::to_string(rank));
        std::uint64_t elems = 1;
        for (std::uint32_t k = 0; k < rank; ++k) {
            r.dims.push_back(detail::get<std::uint64_t>(is, source));
            if (r.dims.back() != 0 && elems > limit / r.dims.back())  // also keeps the product from wrapping
                throw Error("format", source, "tensor '" + r.name + "' has implausible dims");
            elems *= r.dims.back();
        }
        const auto bytes = detail::get<std::uint64_t>(is, source);
        if (bytes > limit || bytes != elems * dtype_size(r.dtype))
            throw Error("format", source, "tensor '" + r.name + "' declares " + std::to_string(bytes) + " bytes for its shape");
        r.bytes.resize(bytes);
        if (!is.read(r.bytes.data(), static_cast<std::streamsize>(bytes)))
            throw Error("truncated", source, "the data ends inside tensor '" + r.name + "'");
    }
    return out;
}

template <class L>
void save_state(L& layer, std::ostream& os)
{
    write_records(os, collect_state(layer));
}
template <class L>
void load_state(L& layer, std::istream& is, std::string_view source)
{
    restore_state(layer, read_records(is, source), source);
}

}  // namespace parallax::io
