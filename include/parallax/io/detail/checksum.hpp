// parallax/io/detail/checksum.hpp: CRC-32 (PNG chunks, ISO-HDLC) and 64-bit FNV-1a (checkpoints).
//
// Both are incremental: pass the previous value back in to continue over the next buffer.
//   std::uint32_t c = crc32(bytes);            crc32("123456789") == 0xCBF43926
//   std::uint64_t h = fnv1a64(bytes);          fnv1a64("a") == 0xaf63dc4c8601ec8c
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace parallax::io::detail {

inline constexpr std::array<std::uint32_t, 256> crc32_table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t n = 0; n < 256; ++n) {
        std::uint32_t c = n;
        for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        t[n] = c;
    }
    return t;
}();

inline std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t prev = 0) noexcept
{
    const auto* p = static_cast<const unsigned char*>(data);
    std::uint32_t c = prev ^ 0xFFFFFFFFu;
    for (std::size_t i = 0; i < n; ++i) c = crc32_table[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}
inline std::uint32_t crc32(std::string_view s, std::uint32_t prev = 0) noexcept { return crc32(s.data(), s.size(), prev); }

inline constexpr std::uint64_t fnv1a64_offset = 0xcbf29ce484222325ull;

inline std::uint64_t fnv1a64(const void* data, std::size_t n, std::uint64_t h = fnv1a64_offset) noexcept
{
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
    return h;
}
inline std::uint64_t fnv1a64(std::string_view s, std::uint64_t h = fnv1a64_offset) noexcept { return fnv1a64(s.data(), s.size(), h); }

}  // namespace parallax::io::detail
