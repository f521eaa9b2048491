// parallax/io/detail/font.hpp: text for the PNG figures (io/plot.hpp, io/image_grid.hpp), by stb_truetype.
//
// Layout measures text with a fixed table of DejaVu Sans advance widths (the font the PNG is drawn
// with, from Debian's fonts-dejavu-core), so an SVG and a PNG of one figure are laid out the same
// whatever fonts the machine has. Drawing loads the TrueType file; when it is missing the figure is
// drawn without text and stderr says so once per process.
#pragma once

#include "parallax/config.hpp"
#include "parallax/io/read_file.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

// stb_truetype as a private, per-TU static implementation (as stb_image in io/png.hpp).
PARALLAX_STB_WARNINGS_OFF
#if !defined(__STB_INCLUDE_STB_TRUETYPE_H__)
#define STBTT_STATIC
#define STB_TRUETYPE_IMPLEMENTATION
#include <stb_truetype.h>
#undef STBTT_STATIC
#undef STB_TRUETYPE_IMPLEMENTATION
#endif
PARALLAX_STB_WARNINGS_ON

namespace parallax::io::detail {

inline constexpr const char* default_font = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

// UTF-8 to code points; a malformed byte becomes U+FFFD, so a bad label never stops a figure.
inline std::vector<char32_t> code_points(std::string_view s)
{
    std::vector<char32_t> out;
    for (std::size_t i = 0; i < s.size();) {
        const auto b = static_cast<unsigned char>(s[i]);
        const int n = b < 0x80 ? 1 : (b >> 5) == 6 ? 2 : (b >> 4) == 14 ? 3 : (b >> 3) == 30 ? 4 : 0;
        if (n == 0 || i + std::size_t(n) > s.size()) {
            out.push_back(0xFFFD);
            ++i;
            continue;
        }
        char32_t c = n == 1 ? b : b & (0x7F >> n);
        bool ok = true;
        for (int k = 1; k < n; ++k) {
            const auto t = static_cast<unsigned char>(s[i + std::size_t(k)]);
            ok = ok && (t >> 6) == 2;
            c = (c << 6) | (t & 0x3F);
        }
        out.push_back(ok ? c : char32_t{0xFFFD});
        i += ok ? std::size_t(n) : 1;
    }
    return out;
}

// Advance widths of DejaVu Sans 2.37 for ASCII 32..126, in font units (2048 per em), read from the
// font's hmtx table with stbtt_GetCodepointHMetrics.
inline constexpr std::uint16_t dejavu_advance[95] = {
    651,  821,  942,  1716, 1303, 1946, 1597, 563,  799,  799,  1024, 1716, 651,  739,  651,  690,  1303, 1303, 1303,
    1303, 1303, 1303, 1303, 1303, 1303, 1303, 690,  690,  1716, 1716, 1716, 1087, 2048, 1401, 1405, 1430, 1577, 1294,
    1178, 1587, 1540, 604,  604,  1343, 1141, 1767, 1532, 1612, 1235, 1612, 1423, 1300, 1251, 1499, 1401, 2025, 1403,
    1251, 1403, 799,  690,  799,  1716, 1024, 1024, 1255, 1300, 1126, 1300, 1260, 721,  1300, 1298, 569,  569,  1186,
    569,  1995, 1298, 1253, 1300, 1300, 842,  1067, 803,  1298, 1212, 1675, 1212, 1212, 1075, 1303, 690,  1303, 1716};

// Width in pixels of `s` at font size `size` (the em, as SVG's font-size), for layout.
inline double text_width(std::string_view s, double size)
{
    double units = 0;
    for (char32_t c : code_points(s)) {
        if (c >= 32 && c < 127) units += dejavu_advance[c - 32];
        else if (c == 0xB1 || c == 0xD7 || c == 0x2212) units += 1716;  // ± × −, as wide as +
        else if (c == 0x2014) units += 2048;
        else units += 1303;  // a digit's width: near the mean for what figures carry (°, µ, –)
    }
    return units * size / 2048.0;
}

// Coverage of a rendered string, positioned against its pen origin (left end of the baseline).
struct TextMask {
    int width = 0, height = 0;  // pixels
    int left = 0, top = 0;      // the mask's top-left relative to the pen origin (top < 0: above the baseline)
    std::vector<float> alpha;   // (height, width), in [0, 1]
};

class Font {
public:
    // Loads a TrueType file; false if it is missing or not a font (the caller then draws no text).
    bool load(const std::filesystem::path& path)
    {
        std::error_code ec;
        if (!std::filesystem::is_regular_file(path, ec)) return false;
        try {
            const auto bytes = read_file(path, std::uint64_t{1} << 26);
            data_.assign(bytes.begin(), bytes.end());
        } catch (const std::exception&) {
            return false;
        }
        const int offset = stbtt_GetFontOffsetForIndex(data_.data(), 0);
        loaded_ = offset >= 0 && stbtt_InitFont(&info_, data_.data(), offset) != 0;
        return loaded_;
    }
    bool loaded() const noexcept { return loaded_; }

    // The string at `size` px per em, with the font's own advances and kerning.
    TextMask render(std::string_view text, double size) const
    {
        TextMask m;
        if (!loaded_ || size <= 0) return m;
        const auto cps = code_points(text);
        const float scale = stbtt_ScaleForMappingEmToPixels(&info_, static_cast<float>(size));
        int ascent = 0, descent = 0, gap = 0;
        stbtt_GetFontVMetrics(&info_, &ascent, &descent, &gap);
        m.top = static_cast<int>(std::floor(-ascent * scale)) - 1;
        m.height = static_cast<int>(std::ceil((ascent - descent) * scale)) + 3;
        double pen = 0;
        std::vector<double> pens(cps.size());
        for (std::size_t i = 0; i < cps.size(); ++i) {
            pens[i] = pen;
            int adv = 0, lsb = 0;
            stbtt_GetCodepointHMetrics(&info_, static_cast<int>(cps[i]), &adv, &lsb);
            pen += adv * scale;
            if (i + 1 < cps.size()) pen += stbtt_GetCodepointKernAdvance(&info_, static_cast<int>(cps[i]), static_cast<int>(cps[i + 1])) * scale;
        }
        m.left = -1;
        m.width = static_cast<int>(std::ceil(pen)) + 4;
        m.alpha.assign(std::size_t(m.width) * std::size_t(m.height), 0.f);
        std::vector<unsigned char> glyph;
        for (std::size_t i = 0; i < cps.size(); ++i) {
            const int cp = static_cast<int>(cps[i]);
            const float shift = static_cast<float>(pens[i] - std::floor(pens[i]));
            int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
            stbtt_GetCodepointBitmapBoxSubpixel(&info_, cp, scale, scale, shift, 0.f, &x0, &y0, &x1, &y1);
            const int gw = x1 - x0, gh = y1 - y0;
            if (gw <= 0 || gh <= 0) continue;
            glyph.assign(std::size_t(gw) * std::size_t(gh), 0);
            stbtt_MakeCodepointBitmapSubpixel(&info_, glyph.data(), gw, gh, gw, scale, scale, shift, 0.f, cp);
            const int ox = static_cast<int>(std::floor(pens[i])) + x0 - m.left, oy = y0 - m.top;
            for (int y = 0; y < gh; ++y)
                for (int x = 0; x < gw; ++x) {
                    const int mx = ox + x, my = oy + y;
                    if (mx < 0 || my < 0 || mx >= m.width || my >= m.height) continue;
                    float& a = m.alpha[std::size_t(my) * std::size_t(m.width) + std::size_t(mx)];
                    a = std::min(1.f, a + glyph[std::size_t(y) * std::size_t(gw) + std::size_t(x)] / 255.f);
                }
        }
        return m;
    }

private:
    std::vector<unsigned char> data_;
    stbtt_fontinfo info_{};
    bool loaded_ = false;
};

// The one message a missing font earns: figures are still written, without text.
inline void warn_missing_font(const std::filesystem::path& path)
{
    static std::atomic<bool> warned{false};
    if (!warned.exchange(true))
        std::fprintf(stderr, "parallax::io: font %s not found or unreadable; PNG figures are written without text "
                             "(install fonts-dejavu-core; the SVG figures are unaffected)\n", path.string().c_str());
}

}  // namespace parallax::io::detail
