// parallax/io/detail/figure.hpp: the drawing list behind io/plot.hpp and io/image_grid.hpp.
//
// A figure is laid out once into a list of items in pixel coordinates (y down, as SVG and PNG),
// then written by one of two back ends: SVG text (vector shapes, <text> elements) or an RGB raster
// (anti-aliased coverage, stb_truetype text). Both read the same list, so the two files agree.
#pragma once

#include "parallax/io/detail/font.hpp"
#include "parallax/io/png.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace parallax::io {

struct Rgb {
    std::uint8_t r = 0, g = 0, b = 0;
    friend bool operator==(const Rgb&, const Rgb&) = default;
};

namespace detail {

// matplotlib's "tab10" palette: distinguishable, and familiar from the thesis's figures.
inline constexpr std::array<Rgb, 10> palette = {{{31, 119, 180}, {255, 127, 14}, {44, 160, 44}, {214, 39, 40}, {148, 103, 189},
                                                  {140, 86, 75}, {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207}}};

struct Point {
    double x = 0, y = 0;
};

enum class Anchor { start, middle, end };

struct Item {
    enum class Kind { polyline, polygon, circle, rect, text, image } kind = Kind::polyline;
    std::vector<Point> points{};  // polyline, polygon; circle: centre; rect/image: top-left, bottom-right
    Rgb colour{};               // stroke (polyline, rect outline) or fill
    double alpha = 1;
    double width = 1;       // stroke width; circle: radius
    bool fill = true;       // rect: filled (else outlined with `width`)
    std::string text{};     // text: UTF-8
    double size = 12;       // text: px per em
    Anchor anchor = Anchor::start;
    bool vertical = false;  // text turned 90 degrees anticlockwise (a y-axis label)
    std::size_t image = 0;  // image: index into Drawing::images
    bool clip = false;      // drawn only inside Drawing::clip (data inside a plot's frame)
};

struct Drawing {
    std::size_t width = 0, height = 0;
    Rgb background{255, 255, 255};
    std::array<Point, 2> clip{};  // top-left, bottom-right: where items marked `clip` may draw
    std::vector<Item> items;
    std::vector<Image8> images;  // RGB, native size; image items scale them by nearest neighbour

    void line(std::vector<Point> pts, Rgb c, double w, double alpha = 1)
    {
        items.push_back({Item::Kind::polyline, std::move(pts), c, alpha, w});
    }
    void polygon(std::vector<Point> pts, Rgb c, double alpha = 1)
    {
        items.push_back({Item::Kind::polygon, std::move(pts), c, alpha});
    }
    void circle(Point p, double r, Rgb c, double alpha = 1) { items.push_back({Item::Kind::circle, {p}, c, alpha, r}); }
    void rect(Point a, Point b, Rgb c, bool filled, double w = 1, double alpha = 1)
    {
        Item it{Item::Kind::rect, {a, b}, c, alpha, w};
        it.fill = filled;
        items.push_back(std::move(it));
    }
    void text(Point p, std::string s, double size, Rgb c, Anchor a = Anchor::start, bool vertical = false)
    {
        Item it{Item::Kind::text, {p}, c};
        it.text = std::move(s);
        it.size = size;
        it.anchor = a;
        it.vertical = vertical;
        items.push_back(std::move(it));
    }
    void image(Point a, Point b, Image8 img)
    {
        Item it{Item::Kind::image, {a, b}};
        it.image = images.size();
        images.push_back(std::move(img));
        items.push_back(std::move(it));
    }
};

// ---- SVG ----------------------------------------------------------------------------------------

inline std::string svg_escape(std::string_view s)
{
    std::string out;
    for (char c : s) {
        switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            default: out += c;
        }
    }
    return out;
}

inline std::string num(double v)
{
    char b[32];
    std::snprintf(b, sizeof b, "%.2f", std::abs(v) < 5e-3 ? 0.0 : v);
    return b;
}

inline std::string svg_colour(Rgb c)
{
    char b[8];
    std::snprintf(b, sizeof b, "#%02x%02x%02x", c.r, c.g, c.b);
    return b;
}

inline std::string base64(const unsigned char* p, std::size_t n)
{
    static constexpr char abc[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((n + 2) / 3 * 4);
    for (std::size_t i = 0; i < n; i += 3) {
        const std::uint32_t v = std::uint32_t{p[i]} << 16 | (i + 1 < n ? std::uint32_t{p[i + 1]} << 8 : 0) | (i + 2 < n ? p[i + 2] : 0);
        out += abc[v >> 18 & 63];
        out += abc[v >> 12 & 63];
        out += i + 1 < n ? abc[v >> 6 & 63] : '=';
        out += i + 2 < n ? abc[v & 63] : '=';
    }
    return out;
}

inline std::string to_svg(const Drawing& d)
{
    std::string s = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" +
                    std::to_string(d.width) + "\" height=\"" + std::to_string(d.height) + "\" viewBox=\"0 0 " + std::to_string(d.width) +
                    " " + std::to_string(d.height) + "\" font-family=\"DejaVu Sans, Verdana, sans-serif\">\n";
    s += "<rect x=\"0\" y=\"0\" width=\"" + std::to_string(d.width) + "\" height=\"" + std::to_string(d.height) + "\" fill=\"" +
         svg_colour(d.background) + "\"/>\n";
    const bool clips = std::any_of(d.items.begin(), d.items.end(), [](const Item& it) { return it.clip; });
    if (clips)
        s += "<defs><clipPath id=\"frame\"><rect x=\"" + num(d.clip[0].x) + "\" y=\"" + num(d.clip[0].y) + "\" width=\"" +
             num(d.clip[1].x - d.clip[0].x) + "\" height=\"" + num(d.clip[1].y - d.clip[0].y) + "\"/></clipPath></defs>\n";
    auto opacity = [](const char* attr, double a) { return a < 1 ? std::string(" ") + attr + "=\"" + num(a) + "\"" : std::string(); };
    auto points = [](const std::vector<Point>& pts) {
        std::string p;
        for (std::size_t i = 0; i < pts.size(); ++i) {
            // Appended piece by piece: `" " + num(...)` trips GCC 12's false -Wrestrict at -O3 (GCC PR 105329).
            if (i) p += ' ';
            p += num(pts[i].x);
            p += ',';
            p += num(pts[i].y);
        }
        return p;
    };
    for (const Item& it : d.items) {
        if (it.clip) s += "<g clip-path=\"url(#frame)\">";
        switch (it.kind) {
            case Item::Kind::polyline:
                s += "<polyline points=\"" + points(it.points) + "\" fill=\"none\" stroke=\"" + svg_colour(it.colour) + "\" stroke-width=\"" +
                     num(it.width) + "\" stroke-linejoin=\"round\" stroke-linecap=\"round\"" + opacity("stroke-opacity", it.alpha) + "/>\n";
                break;
            case Item::Kind::polygon:
                s += "<polygon points=\"" + points(it.points) + "\" fill=\"" + svg_colour(it.colour) + "\"" + opacity("fill-opacity", it.alpha) +
                     "/>\n";
                break;
            case Item::Kind::circle:
                s += "<circle cx=\"" + num(it.points[0].x) + "\" cy=\"" + num(it.points[0].y) + "\" r=\"" + num(it.width) + "\" fill=\"" +
                     svg_colour(it.colour) + "\"" + opacity("fill-opacity", it.alpha) + "/>\n";
                break;
            case Item::Kind::rect: {
                const Point a = it.points[0], b = it.points[1];
                s += "<rect x=\"" + num(a.x) + "\" y=\"" + num(a.y) + "\" width=\"" + num(b.x - a.x) + "\" height=\"" + num(b.y - a.y) + "\"";
                if (it.fill) s += " fill=\"" + svg_colour(it.colour) + "\"" + opacity("fill-opacity", it.alpha);
                else s += " fill=\"none\" stroke=\"" + svg_colour(it.colour) + "\" stroke-width=\"" + num(it.width) + "\"" + opacity("stroke-opacity", it.alpha);
                s += "/>\n";
                break;
            }
            case Item::Kind::text: {
                const char* anchor = it.anchor == Anchor::start ? "start" : it.anchor == Anchor::middle ? "middle" : "end";
                const Point p = it.points[0];
                s += "<text x=\"" + num(p.x) + "\" y=\"" + num(p.y) + "\" font-size=\"" + num(it.size) + "\" text-anchor=\"" + anchor +
                     "\" fill=\"" + svg_colour(it.colour) + "\"";
                if (it.vertical) s += " transform=\"rotate(-90 " + num(p.x) + " " + num(p.y) + ")\"";
                s += ">" + svg_escape(it.text) + "</text>\n";
                break;
            }
            case Item::Kind::image: {
                const Point a = it.points[0], b = it.points[1];
                const Image8& img = d.images[it.image];
                int len = 0;
                std::unique_ptr<unsigned char, StbFree> png(stbi_write_png_to_mem(img.pixels.data(), static_cast<int>(img.width * img.channels),
                                                                                  static_cast<int>(img.width), static_cast<int>(img.height),
                                                                                  static_cast<int>(img.channels), &len));
                // pixelated: the point of an upscaled 64x64 prediction is to see its pixels, not a blur.
                s += "<image x=\"" + num(a.x) + "\" y=\"" + num(a.y) + "\" width=\"" + num(b.x - a.x) + "\" height=\"" + num(b.y - a.y) +
                     "\" preserveAspectRatio=\"none\" style=\"image-rendering:pixelated\" href=\"data:image/png;base64," +
                     (png ? base64(png.get(), static_cast<std::size_t>(len)) : std::string()) + "\"/>\n";
                break;
            }
        }
        if (it.clip) s.insert(s.size() - 1, "</g>");
    }
    return s + "</svg>\n";
}

// ---- raster -------------------------------------------------------------------------------------

// Coverage of one item is collected in a mask over its bounding box (max over the item's parts, so
// a polyline's joints are not blended twice), then blended once into the RGB image.
class Raster {
public:
    Raster(std::size_t w, std::size_t h, Rgb bg) : img_{w, h, 3, std::vector<std::uint8_t>(w * h * 3)}
    {
        for (std::size_t i = 0; i < w * h; ++i) img_.pixels[3 * i] = bg.r, img_.pixels[3 * i + 1] = bg.g, img_.pixels[3 * i + 2] = bg.b;
    }
    Image8& image() noexcept { return img_; }

    void draw(const Drawing& d, const Font* font)
    {
        for (const Item& it : d.items) {
            clip_ = it.clip ? d.clip : std::array<Point, 2>{Point{0, 0}, Point{double(img_.width), double(img_.height)}};
            switch (it.kind) {
                case Item::Kind::polyline: polyline(it); break;
                case Item::Kind::polygon: polygon(it); break;
                case Item::Kind::circle: circle(it); break;
                case Item::Kind::rect: rect(it); break;
                case Item::Kind::text:
                    if (font && font->loaded()) text(it, *font);
                    break;
                case Item::Kind::image: image(it, d.images[it.image]); break;
            }
        }
    }

private:
    struct Mask {
        int x0 = 0, y0 = 0, w = 0, h = 0;
        std::vector<float> a;
        float& at(int x, int y) { return a[std::size_t(y - y0) * std::size_t(w) + std::size_t(x - x0)]; }
    };
    Mask mask(double xa, double ya, double xb, double yb) const
    {
        Mask m;
        m.x0 = std::max(static_cast<int>(std::floor(clip_[0].x)), static_cast<int>(std::floor(xa)));
        m.y0 = std::max(static_cast<int>(std::floor(clip_[0].y)), static_cast<int>(std::floor(ya)));
        const int x1 = std::min(static_cast<int>(std::ceil(clip_[1].x)), static_cast<int>(std::ceil(xb)) + 1);
        const int y1 = std::min(static_cast<int>(std::ceil(clip_[1].y)), static_cast<int>(std::ceil(yb)) + 1);
        m.w = std::max(0, x1 - m.x0);
        m.h = std::max(0, y1 - m.y0);
        m.a.assign(std::size_t(m.w) * std::size_t(m.h), 0.f);
        return m;
    }
    void blend(const Mask& m, Rgb c, double alpha)
    {
        for (int y = 0; y < m.h; ++y)
            for (int x = 0; x < m.w; ++x) {
                const double a = alpha * m.a[std::size_t(y) * std::size_t(m.w) + std::size_t(x)];
                if (a <= 0) continue;
                std::uint8_t* p = &img_.pixels[(std::size_t(m.y0 + y) * img_.width + std::size_t(m.x0 + x)) * 3];
                const std::uint8_t v[3] = {c.r, c.g, c.b};
                for (int k = 0; k < 3; ++k) p[k] = static_cast<std::uint8_t>(std::lround(p[k] + (v[k] - p[k]) * std::min(a, 1.0)));
            }
    }
    // Pixel centres at (x + 0.5, y + 0.5); coverage falls off over one pixel at the edge.
    static float edge(double inside) { return static_cast<float>(std::clamp(inside + 0.5, 0.0, 1.0)); }

    void polyline(const Item& it)
    {
        if (it.points.empty() || it.width <= 0) return;
        const double r = it.width / 2;
        double xa = 1e300, ya = 1e300, xb = -1e300, yb = -1e300;
        for (const Point& p : it.points) xa = std::min(xa, p.x), ya = std::min(ya, p.y), xb = std::max(xb, p.x), yb = std::max(yb, p.y);
        Mask m = mask(xa - r - 1, ya - r - 1, xb + r + 1, yb + r + 1);
        if (m.w == 0 || m.h == 0) return;
        for (std::size_t i = 0; i < it.points.size(); ++i) {
            const Point a = it.points[i], b = it.points[i + 1 < it.points.size() ? i + 1 : i];
            const int sx0 = std::max(m.x0, static_cast<int>(std::floor(std::min(a.x, b.x) - r - 1)));
            const int sx1 = std::min(m.x0 + m.w - 1, static_cast<int>(std::ceil(std::max(a.x, b.x) + r + 1)));
            const int sy0 = std::max(m.y0, static_cast<int>(std::floor(std::min(a.y, b.y) - r - 1)));
            const int sy1 = std::min(m.y0 + m.h - 1, static_cast<int>(std::ceil(std::max(a.y, b.y) + r + 1)));
            const double dx = b.x - a.x, dy = b.y - a.y, len2 = dx * dx + dy * dy;
            for (int y = sy0; y <= sy1; ++y)
                for (int x = sx0; x <= sx1; ++x) {
                    const double px = x + 0.5 - a.x, py = y + 0.5 - a.y;
                    const double t = len2 > 0 ? std::clamp((px * dx + py * dy) / len2, 0.0, 1.0) : 0.0;
                    const double dist = std::hypot(px - t * dx, py - t * dy);
                    float& v = m.at(x, y);
                    v = std::max(v, edge(r - dist));
                }
        }
        blend(m, it.colour, it.alpha);
    }
    // Even-odd scanline fill with four sub-rows per pixel row.
    void polygon(const Item& it)
    {
        if (it.points.size() < 3) return;
        double xa = 1e300, ya = 1e300, xb = -1e300, yb = -1e300;
        for (const Point& p : it.points) xa = std::min(xa, p.x), ya = std::min(ya, p.y), xb = std::max(xb, p.x), yb = std::max(yb, p.y);
        Mask m = mask(xa, ya, xb, yb);
        std::vector<double> xs;
        for (int y = m.y0; y < m.y0 + m.h; ++y)
            for (int sub = 0; sub < 4; ++sub) {
                const double sy = y + (sub + 0.5) / 4;
                xs.clear();
                for (std::size_t i = 0; i < it.points.size(); ++i) {
                    const Point a = it.points[i], b = it.points[(i + 1) % it.points.size()];
                    if ((a.y <= sy) != (b.y <= sy)) xs.push_back(a.x + (sy - a.y) / (b.y - a.y) * (b.x - a.x));
                }
                std::sort(xs.begin(), xs.end());
                for (std::size_t k = 0; k + 1 < xs.size(); k += 2)
                    for (int x = std::max(m.x0, static_cast<int>(std::floor(xs[k]))); x < m.x0 + m.w && x <= xs[k + 1]; ++x) {
                        const double cover = std::clamp(std::min(x + 1.0, xs[k + 1]) - std::max(double(x), xs[k]), 0.0, 1.0);
                        m.at(x, y) += static_cast<float>(cover / 4);
                    }
            }
        blend(m, it.colour, it.alpha);
    }
    void circle(const Item& it)
    {
        const Point c = it.points[0];
        const double r = it.width;
        Mask m = mask(c.x - r - 1, c.y - r - 1, c.x + r + 1, c.y + r + 1);
        for (int y = m.y0; y < m.y0 + m.h; ++y)
            for (int x = m.x0; x < m.x0 + m.w; ++x) m.at(x, y) = edge(r - std::hypot(x + 0.5 - c.x, y + 0.5 - c.y));
        blend(m, it.colour, it.alpha);
    }
    void rect(const Item& it)
    {
        const Point a = it.points[0], b = it.points[1];
        if (!it.fill) {
            Item l = it;
            l.kind = Item::Kind::polyline;
            l.points = {a, {b.x, a.y}, b, {a.x, b.y}, a};
            polyline(l);
            return;
        }
        Mask m = mask(a.x, a.y, b.x, b.y);
        for (int y = m.y0; y < m.y0 + m.h; ++y)
            for (int x = m.x0; x < m.x0 + m.w; ++x) {
                const double cx = std::clamp(std::min(x + 1.0, b.x) - std::max(double(x), a.x), 0.0, 1.0);
                const double cy = std::clamp(std::min(y + 1.0, b.y) - std::max(double(y), a.y), 0.0, 1.0);
                m.at(x, y) = static_cast<float>(cx * cy);
            }
        blend(m, it.colour, it.alpha);
    }
    void text(const Item& it, const Font& font)
    {
        const TextMask t = font.render(it.text, it.size);
        if (t.width == 0) return;
        const double w = text_width(it.text, it.size);
        const double shift = it.anchor == Anchor::start ? 0 : it.anchor == Anchor::middle ? -w / 2 : -w;
        const Point p = it.points[0];
        // Horizontal text: mask (x, y) lands at (p.x + shift + left + x, p.y + top + y). Vertical text is
        // the same mask turned anticlockwise about the pen origin: (x, y) -> (p.x + top + y, p.y - shift - left - x).
        const int ox = static_cast<int>(std::lround(p.x)), oy = static_cast<int>(std::lround(p.y));
        const int s = static_cast<int>(std::lround(shift));
        Mask m;
        if (!it.vertical) m = mask(ox + s + t.left, oy + t.top, ox + s + t.left + t.width - 1, oy + t.top + t.height - 1);
        else m = mask(ox + t.top, oy - s - t.left - t.width + 1, ox + t.top + t.height - 1, oy - s - t.left);
        for (int y = 0; y < t.height; ++y)
            for (int x = 0; x < t.width; ++x) {
                const int X = it.vertical ? ox + t.top + y : ox + s + t.left + x;
                const int Y = it.vertical ? oy - s - t.left - x : oy + t.top + y;
                if (X < m.x0 || Y < m.y0 || X >= m.x0 + m.w || Y >= m.y0 + m.h) continue;
                m.at(X, Y) = t.alpha[std::size_t(y) * std::size_t(t.width) + std::size_t(x)];
            }
        blend(m, it.colour, it.alpha);
    }
    void image(const Item& it, const Image8& src)
    {
        const Point a = it.points[0], b = it.points[1];
        const int x0 = static_cast<int>(std::lround(a.x)), y0 = static_cast<int>(std::lround(a.y));
        const int x1 = static_cast<int>(std::lround(b.x)), y1 = static_cast<int>(std::lround(b.y));
        if (x1 <= x0 || y1 <= y0 || src.width == 0 || src.height == 0) return;
        for (int y = std::max(0, y0); y < std::min(y1, static_cast<int>(img_.height)); ++y)
            for (int x = std::max(0, x0); x < std::min(x1, static_cast<int>(img_.width)); ++x) {
                const std::size_t sx = std::size_t(x - x0) * src.width / std::size_t(x1 - x0);  // nearest neighbour
                const std::size_t sy = std::size_t(y - y0) * src.height / std::size_t(y1 - y0);
                std::uint8_t* p = &img_.pixels[(std::size_t(y) * img_.width + std::size_t(x)) * 3];
                for (std::size_t k = 0; k < 3; ++k) p[k] = src.at(sy, sx, src.channels >= 3 ? k : 0);
            }
    }

    Image8 img_;
    std::array<Point, 2> clip_{};
};

inline Image8 rasterize(const Drawing& d, const std::filesystem::path& font_path)
{
    Font font;
    const bool has_text = std::any_of(d.items.begin(), d.items.end(), [](const Item& it) { return it.kind == Item::Kind::text; });
    if (has_text && !font.load(font_path)) warn_missing_font(font_path);
    Raster r(d.width, d.height, d.background);
    r.draw(d, &font);
    return std::move(r.image());
}

}  // namespace detail
}  // namespace parallax::io
