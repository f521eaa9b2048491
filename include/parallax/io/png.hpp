// parallax/io/png.hpp: PNG files to and from 8-bit and 16-bit images and float tensors.
//
// Image8 / Image16 are row-major, interleaved (H, W, C) pixels, the layout of Tensor<Shape<H, W, C>>.
// Decoding is stb_image's; 8-bit encoding is stb_image_write's; 16-bit (depth in mm, CONVENTIONS.md)
// is encoded here because stb cannot. Every chunk CRC is verified before decoding, so a flipped byte
// is an error ("checksum"), never a silently different image. Writers are atomic (io/atomic_file.hpp).
//   auto img = parallax::io::read_png("left/000000.png", 3);           // grey/RGBA become RGB
//   parallax::io::read_png_into("left/000000.png", batch, b);          // sample b of Tensor<Shape<64,64,3>>
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/tensor.hpp"
#include "parallax/io/atomic_file.hpp"
#include "parallax/io/detail/checksum.hpp"
#include "parallax/io/error.hpp"
#include "parallax/io/read_file.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

// stb as private, per-TU static implementations: any number of TUs may include this header
// without duplicate symbols. Only the PNG codec, from memory (we read files ourselves).
PARALLAX_STB_WARNINGS_OFF
#if !defined(STBI_INCLUDE_STB_IMAGE_H)
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#define STBI_NO_STDIO
#define STBI_NO_LINEAR
#define STBI_NO_HDR
#include <stb_image.h>
#undef STB_IMAGE_STATIC
#undef STB_IMAGE_IMPLEMENTATION
#undef STBI_ONLY_PNG
#undef STBI_NO_STDIO
#undef STBI_NO_LINEAR
#undef STBI_NO_HDR
#endif
#if !defined(INCLUDE_STB_IMAGE_WRITE_H)
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#include <stb_image_write.h>
#undef STB_IMAGE_WRITE_STATIC
#undef STB_IMAGE_WRITE_IMPLEMENTATION
#undef STBI_WRITE_NO_STDIO
#endif
PARALLAX_STB_WARNINGS_ON

namespace parallax::io {

struct Image8 {
    std::size_t width = 0, height = 0, channels = 0;
    std::vector<std::uint8_t> pixels;  // (height, width, channels)
    std::uint8_t& at(std::size_t y, std::size_t x, std::size_t c) { return pixels[(y * width + x) * channels + c]; }
    std::uint8_t at(std::size_t y, std::size_t x, std::size_t c) const { return pixels[(y * width + x) * channels + c]; }
};
struct Image16 {
    std::size_t width = 0, height = 0, channels = 0;
    std::vector<std::uint16_t> pixels;  // (height, width, channels)
    std::uint16_t& at(std::size_t y, std::size_t x, std::size_t c) { return pixels[(y * width + x) * channels + c]; }
    std::uint16_t at(std::size_t y, std::size_t x, std::size_t c) const { return pixels[(y * width + x) * channels + c]; }
};

// How a reader treats a file whose channel count differs from the one asked for.
enum class Channels {
    exact,    // an error ("shape"): a dataset with RGBA images where RGB was expected is a bug upstream
    convert,  // grey is replicated, alpha dropped (or added as opaque), RGB averaged to grey by luma
};

// Bounds what a hostile header can make the decoder allocate.
inline constexpr std::uint64_t png_max_pixels = std::uint64_t{1} << 26;  // 8192 x 8192

namespace detail {

inline std::uint32_t be32(const unsigned char* p)
{
    return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}
inline void put_be32(std::vector<unsigned char>& out, std::uint32_t v)
{
    for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<unsigned char>(v >> s));
}

struct PngHeader {
    std::uint32_t width = 0, height = 0;
    int bit_depth = 0, color_type = 0, channels = 0;
};

// Walks the chunk list: signature, IHDR first, every CRC, IEND last. stb_image checks none of the
// CRCs, so without this a damaged IDAT could decode into a plausible but wrong image.
inline PngHeader check_png(std::span<const unsigned char> b, std::string_view name)
{
    static constexpr unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    if (b.empty()) throw Error("truncated", name, "the file is empty");  // and b.data() may be null: no memcmp on it
    if (b.size() < 8 || std::memcmp(b.data(), signature, 8) != 0) {
        if (b.size() < 8 && std::memcmp(b.data(), signature, b.size()) == 0) throw Error("truncated", name, "the file ends inside the PNG signature");
        throw Error("format", name, "not a PNG file (bad signature)");
    }
    PngHeader h;
    std::size_t pos = 8;
    bool first = true;
    for (;;) {
        if (b.size() - pos < 12) throw Error("truncated", name, "the file ends before the IEND chunk (at byte " + std::to_string(pos) + ")");
        const std::uint32_t len = be32(&b[pos]);
        const std::string type(reinterpret_cast<const char*>(&b[pos + 4]), 4);
        if (len > (1u << 31) || b.size() - pos - 12 < len)
            throw Error("truncated", name, "chunk '" + type + "' at byte " + std::to_string(pos) + " runs past the end of the file");
        const std::uint32_t stored = be32(&b[pos + 8 + len]);
        if (crc32(&b[pos + 4], len + 4) != stored) throw Error("checksum", name, "CRC mismatch in chunk '" + type + "' at byte " + std::to_string(pos));
        if (first) {
            if (type != "IHDR" || len != 13) throw Error("format", name, "the first chunk is not a valid IHDR");
            const unsigned char* d = &b[pos + 8];
            h.width = be32(d);
            h.height = be32(d + 4);
            h.bit_depth = d[8];
            h.color_type = d[9];
            switch (h.color_type) {
                case 0: h.channels = 1; break;
                case 2: h.channels = 3; break;
                case 3: h.channels = 3; break;  // palette: stb expands it to RGB
                case 4: h.channels = 2; break;
                case 6: h.channels = 4; break;
                default: throw Error("format", name, "unknown PNG colour type " + std::to_string(h.color_type));
            }
            if (h.width == 0 || h.height == 0) throw Error("format", name, "the image has zero width or height");
            if (std::uint64_t{h.width} * h.height > png_max_pixels)
                throw Error("format", name, "implausible image size " + std::to_string(h.width) + "x" + std::to_string(h.height));
            first = false;
        }
        pos += 12 + len;
        if (type == "IEND") return h;
    }
}

struct StbFree {
    void operator()(void* p) const noexcept { std::free(p); }
};

inline std::string stb_reason()
{
    const char* r = stbi_failure_reason();
    return r ? r : "unknown decoder error";
}

inline void check_image_size(std::size_t w, std::size_t h, std::size_t c, std::size_t n, std::string_view name)
{
    if (w == 0 || h == 0 || c < 1 || c > 4) throw Error("shape", name, "cannot write an image of " + std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(c));
    if (n != w * h * c) throw Error("shape", name, "the image holds " + std::to_string(n) + " values, its size says " + std::to_string(w * h * c));
    if (w > 0x7FFFFFFFu / c / 2 || std::uint64_t{w} * h > png_max_pixels) throw Error("shape", name, "image too large to encode");
}

inline std::string channel_names(std::size_t c)
{
    switch (c) {
        case 1: return "grey";
        case 2: return "grey+alpha";
        case 3: return "RGB";
        case 4: return "RGBA";
        default: return std::to_string(c) + " channels";
    }
}

template <class Pixel>
Pixel* decode(std::span<const unsigned char> b, int want, int& w, int& h, int& c, std::string_view name)
{
    Pixel* p;
    if constexpr (sizeof(Pixel) == 1) p = stbi_load_from_memory(b.data(), static_cast<int>(b.size()), &w, &h, &c, want);
    else p = stbi_load_16_from_memory(b.data(), static_cast<int>(b.size()), &w, &h, &c, want);
    if (!p) throw Error("format", name, "PNG decoding failed: " + stb_reason());
    return p;
}

template <class Image>
Image read_png_impl(const std::filesystem::path& path, std::size_t want_channels, Channels policy, int bits)
{
    const std::string name = path.string();
    if (want_channels > 4) throw Error("shape", name, "cannot read " + std::to_string(want_channels) + " channels from a PNG");
    const std::vector<char> file = read_file(path, 0x7FFFFFFFu);
    std::span<const unsigned char> b(reinterpret_cast<const unsigned char*>(file.data()), file.size());
    const PngHeader hdr = check_png(b, name);
    if (bits == 16 && hdr.bit_depth != 16)
        throw Error("format", name, "expected a 16-bit PNG, the file has " + std::to_string(hdr.bit_depth) + "-bit samples");
    if (want_channels != 0 && static_cast<std::size_t>(hdr.channels) != want_channels && policy == Channels::exact)
        throw Error("shape", name, "expected " + channel_names(want_channels) + ", the file is " + channel_names(static_cast<std::size_t>(hdr.channels)));
    using Pixel = typename decltype(Image::pixels)::value_type;
    int w = 0, h = 0, c = 0;
    std::unique_ptr<Pixel, StbFree> p(decode<Pixel>(b, static_cast<int>(want_channels), w, h, c, name));
    Image img;
    img.width = static_cast<std::size_t>(w);
    img.height = static_cast<std::size_t>(h);
    img.channels = want_channels ? want_channels : static_cast<std::size_t>(c);
    img.pixels.assign(p.get(), p.get() + img.width * img.height * img.channels);
    return img;
}

// The 16-bit encoder: IHDR, one IDAT (zlib by stb), IEND. Rows use the Sub filter: depth maps
// are smooth, so differences to the left neighbour compress far better than raw samples.
inline std::vector<unsigned char> encode_png16(const Image16& img, std::string_view name)
{
    check_image_size(img.width, img.height, img.channels, img.pixels.size(), name);
    const std::size_t bpp = 2 * img.channels, row = img.width * bpp;
    std::vector<unsigned char> raw((row + 1) * img.height);
    for (std::size_t y = 0; y < img.height; ++y) {
        unsigned char* out = &raw[y * (row + 1)];
        out[0] = 1;  // Sub
        const std::uint16_t* in = &img.pixels[y * img.width * img.channels];
        for (std::size_t i = 0; i < img.width * img.channels; ++i) {
            out[1 + 2 * i] = static_cast<unsigned char>(in[i] >> 8);  // PNG samples are big-endian
            out[2 + 2 * i] = static_cast<unsigned char>(in[i] & 0xFF);
        }
        for (std::size_t i = row; i-- > bpp;) out[1 + i] = static_cast<unsigned char>(out[1 + i] - out[1 + i - bpp]);
    }
    if (raw.size() > 0x7FFFFFFFu) throw Error("shape", name, "image too large to encode");
    int zlen = 0;
    std::unique_ptr<unsigned char, StbFree> z(stbi_zlib_compress(raw.data(), static_cast<int>(raw.size()), &zlen, 8));
    if (!z) throw Error("write", name, "zlib compression failed");

    std::vector<unsigned char> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    auto chunk = [&](const char* type, const unsigned char* data, std::size_t n) {
        put_be32(png, static_cast<std::uint32_t>(n));
        const std::size_t start = png.size();
        png.insert(png.end(), type, type + 4);
        png.insert(png.end(), data, data + n);
        put_be32(png, crc32(&png[start], n + 4));
    };
    static constexpr unsigned char color_type[5] = {0, 0, 4, 2, 6};
    std::vector<unsigned char> ihdr;
    put_be32(ihdr, static_cast<std::uint32_t>(img.width));
    put_be32(ihdr, static_cast<std::uint32_t>(img.height));
    ihdr.insert(ihdr.end(), {16, color_type[img.channels], 0, 0, 0});
    chunk("IHDR", ihdr.data(), ihdr.size());
    chunk("IDAT", z.get(), static_cast<std::size_t>(zlen));
    chunk("IEND", nullptr, 0);
    return png;
}

inline void write_bytes(const std::filesystem::path& path, const unsigned char* data, std::size_t n)
{
    write_file_atomic(path, std::span<const std::byte>(reinterpret_cast<const std::byte*>(data), n));
}

template <class T>
std::uint8_t to_u8(T v) noexcept
{
    if (!(v > T(0))) return 0;  // also NaN
    if (v >= T(1)) return 255;
    return static_cast<std::uint8_t>(std::lround(v * T(255)));
}

// Channel conversion of one pixel for Channels::convert (ITU-R BT.601 luma, as stb uses).
template <class P>
void convert_pixel(const P* in, std::size_t cin, P* out, std::size_t cout, P opaque)
{
    if (cin == cout) {
        for (std::size_t c = 0; c < cin; ++c) out[c] = in[c];
        return;
    }
    P grey;
    if (cin <= 2) grey = in[0];
    else grey = static_cast<P>((std::uint32_t{in[0]} * 77 + std::uint32_t{in[1]} * 150 + std::uint32_t{in[2]} * 29) >> 8);
    const P alpha = (cin == 2 || cin == 4) ? in[cin - 1] : opaque;
    switch (cout) {
        case 1: out[0] = grey; break;
        case 2: out[0] = grey, out[1] = alpha; break;
        case 3:
        case 4:
            for (std::size_t c = 0; c < 3; ++c) out[c] = cin <= 2 ? grey : in[c];
            if (cout == 4) out[3] = alpha;
            break;
        default: break;
    }
}

}  // namespace detail

// Reads an 8-bit PNG (16-bit files are reduced to 8 bits by stb). channels = 0 keeps the file's
// channels; 1-4 asks for that many, converting (grey to RGB, RGBA to RGB, ...) unless policy is exact.
inline Image8 read_png(const std::filesystem::path& path, std::size_t channels = 0, Channels policy = Channels::convert)
{
    return detail::read_png_impl<Image8>(path, channels, policy, 8);
}

// Reads a 16-bit PNG (a depth map). An 8-bit file is an error ("format"): scaling it up would turn
// millimetres into nonsense silently.
inline Image16 read_png16(const std::filesystem::path& path, std::size_t channels = 1, Channels policy = Channels::exact)
{
    return detail::read_png_impl<Image16>(path, channels, policy, 16);
}

inline void write_png(const std::filesystem::path& path, const Image8& img)
{
    detail::check_image_size(img.width, img.height, img.channels, img.pixels.size(), path.string());
    int len = 0;
    std::unique_ptr<unsigned char, detail::StbFree> png(stbi_write_png_to_mem(
        img.pixels.data(), static_cast<int>(img.width * img.channels), static_cast<int>(img.width),
        static_cast<int>(img.height), static_cast<int>(img.channels), &len));
    if (!png) throw Error("write", path.string(), "PNG encoding failed");
    detail::write_bytes(path, png.get(), static_cast<std::size_t>(len));
}

inline void write_png16(const std::filesystem::path& path, const Image16& img)
{
    const auto png = detail::encode_png16(img, path.string());
    detail::write_bytes(path, png.data(), png.size());
}

// ---- tensors: values in [0, 1] for 8-bit images, raw * scale for 16-bit ones --------------------

// Sample b of `t` from an image of exactly its size; `source` names the image in errors.
template <std::size_t H, std::size_t W, std::size_t C, class T>
void image_to_tensor(const Image8& img, Tensor<Shape<H, W, C>, T>& t, std::size_t b, std::string_view source, Channels policy = Channels::exact)
{
    PARALLAX_ASSERT(b < t.batch(), "parallax::io::image_to_tensor: batch index past the tensor's batch");
    if (img.width != W || img.height != H)
        throw Error("shape", source, "image is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                                         " (WxH), the tensor expects " + std::to_string(W) + "x" + std::to_string(H));
    if (img.channels != C && policy == Channels::exact)
        throw Error("shape", source, "image is " + detail::channel_names(img.channels) + ", the tensor expects " + detail::channel_names(C));
    T* out = t.sample(b);
    std::uint8_t px[4];
    for (std::size_t i = 0; i < H * W; ++i) {
        detail::convert_pixel<std::uint8_t>(&img.pixels[i * img.channels], img.channels, px, C, 255);
        for (std::size_t c = 0; c < C; ++c) out[i * C + c] = static_cast<T>(px[c]) / T(255);
    }
}

template <std::size_t H, std::size_t W, std::size_t C, class T>
Image8 tensor_to_image(const Tensor<Shape<H, W, C>, T>& t, std::size_t b = 0)
{
    static_assert(C >= 1 && C <= 4, "parallax::io::write_png: a PNG has 1 (grey), 2, 3 (RGB) or 4 (RGBA) channels");
    PARALLAX_ASSERT(b < t.batch(), "parallax::io::tensor_to_image: batch index past the tensor's batch");
    Image8 img{W, H, C, std::vector<std::uint8_t>(H * W * C)};
    const T* in = t.sample(b);
    for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = detail::to_u8(in[i]);
    return img;
}

template <std::size_t H, std::size_t W, std::size_t C, class T>
void image16_to_tensor(const Image16& img, Tensor<Shape<H, W, C>, T>& t, std::size_t b, T scale, std::string_view source)
{
    PARALLAX_ASSERT(b < t.batch(), "parallax::io::image16_to_tensor: batch index past the tensor's batch");
    if (img.width != W || img.height != H || img.channels != C)
        throw Error("shape", source, "image is " + std::to_string(img.width) + "x" + std::to_string(img.height) + "x" +
                                         std::to_string(img.channels) + " (WxHxC), the tensor expects " + std::to_string(W) +
                                         "x" + std::to_string(H) + "x" + std::to_string(C));
    T* out = t.sample(b);
    for (std::size_t i = 0; i < img.pixels.size(); ++i) out[i] = static_cast<T>(img.pixels[i]) * scale;
}

// value / scale, rounded and clamped to [0, 65535] (NaN becomes 0, the "no depth" code).
template <std::size_t H, std::size_t W, std::size_t C, class T>
Image16 tensor_to_image16(const Tensor<Shape<H, W, C>, T>& t, std::size_t b, T scale)
{
    static_assert(C >= 1 && C <= 4, "parallax::io::write_png16: a PNG has 1 to 4 channels");
    PARALLAX_ASSERT(b < t.batch(), "parallax::io::tensor_to_image16: batch index past the tensor's batch");
    PARALLAX_ASSERT(scale > T(0), "parallax::io::tensor_to_image16: scale must be positive");
    Image16 img{W, H, C, std::vector<std::uint16_t>(H * W * C)};
    const T* in = t.sample(b);
    for (std::size_t i = 0; i < img.pixels.size(); ++i) {
        const T v = in[i] / scale;
        img.pixels[i] = !(v > T(0)) ? 0 : v >= T(65535) ? 65535 : static_cast<std::uint16_t>(std::lround(v));
    }
    return img;
}

// Reads a PNG straight into sample b; errors name the file.
template <std::size_t H, std::size_t W, std::size_t C, class T>
void read_png_into(const std::filesystem::path& path, Tensor<Shape<H, W, C>, T>& t, std::size_t b = 0, Channels policy = Channels::exact)
{
    static_assert(C >= 1 && C <= 4, "parallax::io::read_png_into: a PNG has 1 to 4 channels");
    const Image8 img = read_png(path, C, policy);
    image_to_tensor(img, t, b, path.string());
}

template <std::size_t H, std::size_t W, std::size_t C, class T>
void write_png(const std::filesystem::path& path, const Tensor<Shape<H, W, C>, T>& t, std::size_t b = 0)
{
    write_png(path, tensor_to_image(t, b));
}

// 16-bit: tensor value = stored value * scale (scale = 1e-3 turns millimetres into metres).
template <std::size_t H, std::size_t W, std::size_t C, class T>
void read_png16_into(const std::filesystem::path& path, Tensor<Shape<H, W, C>, T>& t, std::size_t b = 0, T scale = T(1))
{
    const Image16 img = read_png16(path, C, Channels::exact);
    image16_to_tensor(img, t, b, scale, path.string());
}

template <std::size_t H, std::size_t W, std::size_t C, class T>
void write_png16(const std::filesystem::path& path, const Tensor<Shape<H, W, C>, T>& t, std::size_t b = 0, T scale = T(1))
{
    write_png16(path, tensor_to_image16(t, b, scale));
}

}  // namespace parallax::io
