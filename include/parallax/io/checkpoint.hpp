// parallax/io/checkpoint.hpp: a whole training state in one versioned, checksummed file.
//
// Layout (little-endian): magic "PLXCKPT\0", u32 format version, u32 reserved, u64 file size,
// metadata (u64 length + JSON text), model records, optimizer-state records (io/serialize.hpp),
// named blobs (RNG states, counters), and a 64-bit FNV-1a of everything before it. Loading checks
// magic, version, size and checksum before parsing, then every name, shape and dtype before it
// writes anything, so a failed load leaves the model and optimizer as they were.
//   parallax::io::save_checkpoint("run/ckpt.bin", net, adam, extras);   // atomic
//   auto extras = parallax::io::load_checkpoint("run/ckpt.bin", net, adam);
#pragma once

#include "parallax/io/atomic_file.hpp"
#include "parallax/io/detail/checksum.hpp"
#include "parallax/io/detail/json_input.hpp"
#include "parallax/io/error.hpp"
#include "parallax/io/read_file.hpp"
#include "parallax/io/serialize.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <istream>
#include <map>
#include <ostream>
#include <span>
#include <streambuf>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace parallax::io {

static_assert(std::endian::native == std::endian::little,
              "parallax::io::checkpoint: the format is little-endian and this build does not byte-swap");

inline constexpr char checkpoint_magic[8] = {'P', 'L', 'X', 'C', 'K', 'P', 'T', '\0'};
inline constexpr std::uint32_t checkpoint_version = 1;
inline constexpr std::size_t checkpoint_header_size = 24;  // magic, version, reserved, file size

// What a checkpoint carries besides tensors: JSON metadata (config, step, git hash...) and named
// byte blobs for small state such as RNG streams (`put(name, rng.state())`).
struct CheckpointExtras {
    Json metadata = Json::object();
    std::map<std::string, std::vector<std::byte>, std::less<>> blobs;

    template <class V>
        requires std::is_trivially_copyable_v<V>
    void put(std::string_view name, const V& value)
    {
        auto& b = blobs[std::string(name)];
        b.resize(sizeof(V));
        std::memcpy(b.data(), &value, sizeof(V));
    }
    template <class V>
        requires std::is_trivially_copyable_v<V> && std::is_default_constructible_v<V>
    V get(std::string_view name, std::string_view source = "checkpoint") const
    {
        const auto it = blobs.find(name);
        if (it == blobs.end()) throw Error("missing", source, "no blob named '" + std::string(name) + "'");
        if (it->second.size() != sizeof(V))
            throw Error("shape", source, "blob '" + std::string(name) + "' has " + std::to_string(it->second.size()) +
                                             " bytes, the type read needs " + std::to_string(sizeof(V)));
        V v{};
        std::memcpy(&v, it->second.data(), sizeof(V));
        return v;
    }
};

// An optimizer without state, for saving and loading weights alone.
struct NoOptimizerState {
    template <class F>
    void visit_state(F&&) {}
};

namespace detail {

// Forwards to another streambuf and hashes every byte on the way, so the checksum needs no second pass.
class HashingStreamBuf : public std::streambuf {
public:
    explicit HashingStreamBuf(std::streambuf* out) : out_(out) {}
    std::uint64_t hash() const noexcept { return hash_; }
    std::uint64_t count() const noexcept { return count_; }

protected:
    std::streamsize xsputn(const char* s, std::streamsize n) override
    {
        hash_ = fnv1a64(s, static_cast<std::size_t>(n), hash_);
        count_ += static_cast<std::uint64_t>(n);
        return out_->sputn(s, n);
    }
    int_type overflow(int_type ch) override
    {
        if (traits_type::eq_int_type(ch, traits_type::eof())) return traits_type::not_eof(ch);
        const char c = traits_type::to_char_type(ch);
        return xsputn(&c, 1) == 1 ? ch : traits_type::eof();
    }
    int sync() override { return out_->pubsync(); }

private:
    std::streambuf* out_;
    std::uint64_t hash_ = fnv1a64_offset;
    std::uint64_t count_ = 0;
};

// Reads a buffer in place (std::ispanstream is C++23).
class MemoryStreamBuf : public std::streambuf {
public:
    MemoryStreamBuf(const char* begin, const char* end)
    {
        char* b = const_cast<char*>(begin);  // the get area is never written through
        setg(b, b, const_cast<char*>(end));
    }
    std::size_t position() const noexcept { return static_cast<std::size_t>(gptr() - eback()); }
};

template <class O>
std::vector<Record> collect_optimizer_state(O& opt)
{
    std::vector<Record> out;
    opt.visit_state([&](std::string_view name, auto values) {
        using T = std::remove_cv_t<typename decltype(values)::element_type>;
        Record r;
        r.name = std::string(name);
        r.dtype = dtype_code<T>();
        r.dims = {values.size()};
        r.bytes.resize(values.size_bytes());
        if (!values.empty()) std::memcpy(r.bytes.data(), values.data(), values.size_bytes());
        out.push_back(std::move(r));
    });
    return out;
}

inline std::uint64_t records_size(const std::vector<Record>& rs)
{
    std::uint64_t n = 8;
    for (const auto& r : rs) n += 4 + r.name.size() + 1 + 4 + 8 * r.dims.size() + 8 + r.bytes.size();
    return n;
}

inline const char* dtype_name(std::uint8_t code) { return code == 0 ? "float32" : code == 1 ? "float64" : code == 2 ? "uint64" : "unknown"; }

// Checks that `records` holds exactly `want` (name, dtype, dims), in any order; `what` is "model" or "optimizer".
inline std::map<std::string, const Record*, std::less<>> match_records(const std::vector<Record>& records, const std::vector<Record>& want,
                                                                       std::string_view what, std::string_view source)
{
    std::map<std::string, const Record*, std::less<>> by_name;
    for (const auto& r : records)
        if (!by_name.emplace(r.name, &r).second) throw Error("format", source, std::string(what) + " tensor '" + r.name + "' appears twice");
    for (const auto& w : want) {
        const auto it = by_name.find(w.name);
        if (it == by_name.end()) throw Error("missing", source, "no " + std::string(what) + " tensor named '" + w.name + "'");
        const Record& r = *it->second;
        if (r.dims != w.dims || r.dtype != w.dtype)
            throw Error("shape", source, std::string(what) + " tensor '" + w.name + "' is " + dtype_name(r.dtype) + " " + shape_text(r.dims) +
                                             " in the file, " + dtype_name(w.dtype) + " " + shape_text(w.dims) + " here");
    }
    if (records.size() != want.size()) {
        std::map<std::string_view, int> wanted;
        for (const auto& w : want) wanted[w.name] = 1;
        for (const auto& r : records)
            if (!wanted.count(r.name)) throw Error("unexpected", source, "the file has a " + std::string(what) + " tensor '" + r.name + "' that is not here");
    }
    return by_name;
}

template <class V>
V read_pod(std::istream& is, std::string_view source, const char* where)
{
    V v{};
    if (!is.read(reinterpret_cast<char*>(&v), sizeof(V))) throw Error("format", source, std::string("the data ends inside ") + where);
    return v;
}

}  // namespace detail

// Saves every parameter and buffer of `model` (anything with visit_parameters), the optimizer's state
// (anything with visit_state) and the extras, atomically.
template <class Model, class Optimizer>
void save_checkpoint(const std::filesystem::path& path, Model& model, Optimizer& opt, const CheckpointExtras& extras = {})
{
    const auto model_records = collect_state(model);
    const auto opt_records = detail::collect_optimizer_state(opt);
    const std::string meta = extras.metadata.dump();
    std::uint64_t size = checkpoint_header_size + 8 + meta.size() + detail::records_size(model_records) + detail::records_size(opt_records) + 8;
    for (const auto& [name, bytes] : extras.blobs) size += 4 + name.size() + 8 + bytes.size();
    size += 8;  // checksum

    write_file_atomic(path, [&](std::ostream& file) {
        detail::HashingStreamBuf hb(file.rdbuf());
        std::ostream os(&hb);
        os.write(checkpoint_magic, 8);
        detail::put<std::uint32_t>(os, checkpoint_version);
        detail::put<std::uint32_t>(os, 0);
        detail::put<std::uint64_t>(os, size);
        detail::put<std::uint64_t>(os, meta.size());
        os.write(meta.data(), static_cast<std::streamsize>(meta.size()));
        write_records(os, model_records);
        write_records(os, opt_records);
        detail::put<std::uint64_t>(os, extras.blobs.size());
        for (const auto& [name, bytes] : extras.blobs) {
            detail::put<std::uint32_t>(os, static_cast<std::uint32_t>(name.size()));
            os.write(name.data(), static_cast<std::streamsize>(name.size()));
            detail::put<std::uint64_t>(os, bytes.size());
            os.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
        }
        os.flush();
        PARALLAX_ASSERT(hb.count() + 8 == size, "parallax::io::save_checkpoint: internal size computation is off");
        detail::put<std::uint64_t>(file, hb.hash());
    });
}

template <class Model>
void save_checkpoint(const std::filesystem::path& path, Model& model, const CheckpointExtras& extras = {})
{
    NoOptimizerState none;
    save_checkpoint(path, model, none, extras);
}

// Loads what save_checkpoint wrote into a model and optimizer of the same structure and returns the
// extras. Errors: "open", "format", "truncated", "version", "checksum", then "missing", "unexpected",
// "shape" naming the tensor. With NoOptimizerState, optimizer state in the file is ignored (weights only).
template <class Model, class Optimizer>
CheckpointExtras load_checkpoint(const std::filesystem::path& path, Model& model, Optimizer& opt)
{
    const std::string src = path.string();
    const std::vector<char> file = read_file(path);
    const std::size_t n = file.size();
    if (n == 0) throw Error("truncated", src, "the file is empty");
    if (n < 8 || std::memcmp(file.data(), checkpoint_magic, 8) != 0) {
        if (std::memcmp(file.data(), checkpoint_magic, std::min<std::size_t>(n, 8)) == 0)
            throw Error("truncated", src, "the file ends inside the checkpoint header (" + std::to_string(n) + " bytes)");
        throw Error("format", src, "not a parallax checkpoint (bad magic)");
    }
    if (n < checkpoint_header_size + 8) throw Error("truncated", src, "the file ends inside the checkpoint header (" + std::to_string(n) + " bytes)");
    std::uint32_t version;
    std::uint64_t declared;
    std::memcpy(&version, file.data() + 8, 4);
    std::memcpy(&declared, file.data() + 16, 8);
    if (version != checkpoint_version)
        throw Error("version", src, "checkpoint format version " + std::to_string(version) + ", this build reads version " + std::to_string(checkpoint_version));
    if (declared > n) throw Error("truncated", src, "the file has " + std::to_string(n) + " bytes, its header says " + std::to_string(declared));
    if (declared < n) throw Error("format", src, "the file has " + std::to_string(n) + " bytes, its header says " + std::to_string(declared) + " (trailing data)");
    std::uint64_t stored;
    std::memcpy(&stored, file.data() + n - 8, 8);
    if (detail::fnv1a64(file.data(), n - 8) != stored) throw Error("checksum", src, "checksum mismatch: the file is damaged");

    // The checksum held, so what follows was written by save_checkpoint; errors now mean a writer bug
    // or a different program's file, and are still reported, never trusted.
    detail::MemoryStreamBuf mb(file.data() + checkpoint_header_size, file.data() + n - 8);
    std::istream is(&mb);
    CheckpointExtras extras;
    const auto meta_len = detail::read_pod<std::uint64_t>(is, src, "the metadata length");
    if (meta_len > n) throw Error("format", src, "implausible metadata length " + std::to_string(meta_len));
    std::string meta(static_cast<std::size_t>(meta_len), '\0');
    if (!is.read(meta.data(), static_cast<std::streamsize>(meta_len))) throw Error("format", src, "the data ends inside the metadata");
    extras.metadata = detail::parse_json_text(meta, src);  // bounded depth: callers walk and dump() it
    const auto model_records = read_records(is, src, n);
    const auto opt_records = read_records(is, src, n);
    const auto nblobs = detail::read_pod<std::uint64_t>(is, src, "the blob count");
    if (nblobs > n) throw Error("format", src, "implausible blob count " + std::to_string(nblobs));
    for (std::uint64_t i = 0; i < nblobs; ++i) {
        const auto len = detail::read_pod<std::uint32_t>(is, src, "a blob name length");
        if (len > 4096) throw Error("format", src, "implausible blob name length " + std::to_string(len));
        std::string name(len, '\0');
        if (!is.read(name.data(), len)) throw Error("format", src, "the data ends inside a blob name");
        const auto size = detail::read_pod<std::uint64_t>(is, src, "a blob size");
        if (size > n) throw Error("format", src, "blob '" + name + "' declares an implausible size");
        std::vector<std::byte> bytes(static_cast<std::size_t>(size));
        if (!is.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size)))
            throw Error("format", src, "the data ends inside blob '" + name + "'");
        extras.blobs[std::move(name)] = std::move(bytes);
    }
    if (mb.position() != n - 8 - checkpoint_header_size) throw Error("format", src, "unexpected bytes after the last section");

    // Validate everything, then write: a failed load changes nothing.
    const auto refs = state_refs(model);
    const auto model_by_name = detail::match_records(model_records, collect_state(refs), "model", src);
    std::map<std::string, const Record*, std::less<>> opt_by_name;
    constexpr bool weights_only = std::is_same_v<Optimizer, NoOptimizerState>;
    if constexpr (!weights_only) opt_by_name = detail::match_records(opt_records, detail::collect_optimizer_state(opt), "optimizer", src);

    for (const auto& t : refs) {
        const Record& r = *model_by_name.find(t.name)->second;
        if (t.bytes) std::memcpy(t.data, r.bytes.data(), t.bytes);
    }
    if constexpr (!weights_only)
        opt.visit_state([&](std::string_view name, auto values) {
            const Record& r = *opt_by_name.find(name)->second;
            if (!values.empty()) std::memcpy(values.data(), r.bytes.data(), values.size_bytes());
        });
    return extras;
}

template <class Model>
CheckpointExtras load_checkpoint(const std::filesystem::path& path, Model& model)
{
    NoOptimizerState none;
    return load_checkpoint(path, model, none);
}

}  // namespace parallax::io
