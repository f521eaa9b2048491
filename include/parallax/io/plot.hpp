// parallax/io/plot.hpp: line plots a reader can read, as SVG (vector text) and PNG (DejaVu Sans text).
//
// Series are lines with optional mean +- std bands and markers; axes get "nice" numbered ticks
// (1, 2, 2.5, 5 x 10^k), labels, a title and a legend; circles in data units, equal aspect and a
// scale bar make the same Plot a map (a top view). Auto ranges widen to the nearest ticks. Sizes of
// text and lines are pixels of a 640x400 figure and grow with sqrt(area), so a 1280x800 PNG is the
// 640x400 SVG at twice the resolution. Files are written atomically; errors name the file.
//   parallax::io::Plot p{.title = "Learning curve", .x_label = "steps", .y_label = "mission progress (%)"};
//   p.add_series({.label = "view synthesis", .x = steps, .y = mean, .y_std = sd});
//   p.write_svg("progress.svg"); p.write_png("progress.png");   // 640x400 and 1280x800 by default
#pragma once

#include "parallax/io/atomic_file.hpp"
#include "parallax/io/detail/figure.hpp"
#include "parallax/io/error.hpp"
#include "parallax/io/png.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace parallax::io {

struct Series {
    std::string label{};        // legend text; empty: not in the legend
    std::vector<double> x{}, y{};  // equal lengths; a non-finite y breaks the line
    std::vector<double> y_std{};  // empty, or one per y: a band from y - std to y + std
    std::optional<Rgb> colour{};  // default: the next colour of the tab10 palette
    double line_width = 2;      // 0: no line (markers only)
    double marker_size = 0;     // marker radius; 0: no markers
};

// Filled circles whose radii are in x-axis data units (obstacles on a map; use equal_aspect).
struct Circles {
    std::string label{};
    std::vector<double> x{}, y{}, radius{};
    std::optional<Rgb> colour{};
    double alpha = 1;
};

enum class LegendPlace { best, upper_left, upper_right, lower_left, lower_right, outside, none };

struct Plot {
    static constexpr double auto_range = std::numeric_limits<double>::quiet_NaN();
    std::string title{}, x_label{}, y_label{};  // labels carry units: "steps", "loss (L1)", "x (m)"
    double x_min = auto_range, x_max = auto_range, y_min = auto_range, y_max = auto_range;
    bool equal_aspect = false;            // one data unit is as long on both axes (maps)
    bool grid = true;
    LegendPlace legend = LegendPlace::best;  // best: the frame corner that covers the fewest data points
    double scale_bar = 0;                 // > 0: a bar this many x units long, bottom left, labelled:
    std::string scale_bar_label{};        // e.g. "5 m"
    std::filesystem::path font = detail::default_font;  // PNG text; missing: no text, one note on stderr
    std::vector<Series> series{};
    std::vector<Circles> circles{};

    Plot& add_series(Series s)
    {
        series.push_back(std::move(s));
        return *this;
    }
    Plot& add_circles(Circles c)
    {
        circles.push_back(std::move(c));
        return *this;
    }

    // The figure as SVG text / an RGB image; `name` is what errors call it.
    std::string svg(std::size_t width = 640, std::size_t height = 400, std::string_view name = "plot") const;
    Image8 render(std::size_t width = 1280, std::size_t height = 800, std::string_view name = "plot") const;
    void write_svg(const std::filesystem::path& path, std::size_t width = 640, std::size_t height = 400) const
    {
        write_file_atomic(path, svg(width, height, path.string()));
    }
    void write_png(const std::filesystem::path& path, std::size_t width = 1280, std::size_t height = 800) const
    {
        io::write_png(path, render(width, height, path.string()));
    }
};

namespace detail {

struct Ticks {
    double lo = 0, hi = 1, step = 0.2;  // the axis range (widened to ticks unless fixed) and the tick step
    std::vector<double> values;
    std::vector<std::string> labels;
};

// The fewest decimals (up to 9) that show v exactly.
inline int decimals_of(double v)
{
    int d = 0;
    for (double m = 1; d < 9 && std::abs(v * m - std::round(v * m)) > 1e-6 * std::max(1.0, std::abs(v * m)); m *= 10) ++d;
    return d;
}

// Tick labels share the step's decimals; once numbers reach 10^4 each label takes a k or M suffix
// ("250k", "1.25M" read faster than "250000", "1250000").
inline std::vector<std::string> tick_labels(const std::vector<double>& v, double step)
{
    double top = 0;
    for (double x : v) top = std::max(top, std::abs(x));
    const bool si = top >= 1e4 && step >= 1e3;
    const int decimals = decimals_of(step);
    std::vector<std::string> out;
    for (double x : v) {
        char b[48];
        if (std::abs(x) < step * 1e-9) x = 0;  // no "-0" or "1e-17"
        if (si) {
            const double a = std::abs(x), div = a >= 1e6 ? 1e6 : a >= 1e3 ? 1e3 : 1;
            std::snprintf(b, sizeof b, "%.*f%s", decimals_of(x / div), x / div, div == 1e6 ? "M" : div == 1e3 ? "k" : "");
        } else {
            std::snprintf(b, sizeof b, "%.*f", decimals, x);
        }
        out.emplace_back(b);
    }
    return out;
}

// Steps 1, 2, 2.5, 5 x 10^k giving 4 to 9 ticks; the one whose widened range wastes least (and
// whose count is nearest 6) wins. Fixed ends (fix_lo / fix_hi) are kept, with ticks inside them.
inline Ticks nice_ticks(double lo, double hi, bool fix_lo = false, bool fix_hi = false)
{
    if (!std::isfinite(lo) || !std::isfinite(hi)) lo = 0, hi = 1;
    if (hi < lo) std::swap(lo, hi);
    if (hi == lo) {
        const double pad = lo == 0 ? 1 : std::abs(lo) * 0.1;
        if (!fix_lo) lo -= pad;
        if (!fix_hi || fix_lo) hi += pad;
    }
    const double span = hi - lo;
    Ticks best;
    double best_cost = std::numeric_limits<double>::infinity();
    const int k0 = static_cast<int>(std::floor(std::log10(span))) - 2;
    for (int k = k0; k <= k0 + 3; ++k)
        for (double m : {1.0, 2.0, 2.5, 5.0}) {
            const double step = m * std::pow(10.0, k);
            const double a = fix_lo ? lo : std::floor(lo / step + 1e-9) * step;
            const double b = fix_hi ? hi : std::ceil(hi / step - 1e-9) * step;
            const double first = std::ceil(a / step - 1e-9) * step, last = std::floor(b / step + 1e-9) * step;
            const int n = static_cast<int>(std::lround((last - first) / step)) + 1;
            if (n < 4 || n > 9) continue;
            const double cost = (b - a) / span + 0.05 * std::abs(n - 6) + (m == 2.5 ? 0.02 : 0.0);  // 2.5 only when it fits better
            if (cost < best_cost) {
                best_cost = cost;
                best.lo = a, best.hi = b, best.step = step;
                best.values.clear();
                for (int i = 0; i < n; ++i) best.values.push_back(first + i * step);
            }
        }
    if (best.values.empty()) best.values = {lo, hi}, best.lo = lo, best.hi = hi, best.step = span;  // unreachable for finite spans
    best.labels = tick_labels(best.values, best.step);
    return best;
}

inline void check_plot(const Plot& p, std::size_t width, std::size_t height, std::string_view name)
{
    if (width < 64 || height < 64 || width > 8192 || height > 8192)
        throw Error("shape", name, "a figure must be 64 to 8192 pixels wide and high, not " + std::to_string(width) + "x" + std::to_string(height));
    for (const Series& s : p.series) {
        if (s.x.size() != s.y.size())
            throw Error("shape", name, "series '" + s.label + "' has " + std::to_string(s.x.size()) + " x values and " + std::to_string(s.y.size()) + " y values");
        if (!s.y_std.empty() && s.y_std.size() != s.y.size())
            throw Error("shape", name, "series '" + s.label + "' has " + std::to_string(s.y_std.size()) + " std values for " + std::to_string(s.y.size()) + " points");
    }
    for (const Circles& c : p.circles)
        if (c.x.size() != c.y.size() || c.radius.size() != c.x.size())
            throw Error("shape", name, "circles '" + c.label + "' have " + std::to_string(c.x.size()) + " x, " + std::to_string(c.y.size()) + " y and " +
                                           std::to_string(c.radius.size()) + " radius values");
}

inline Drawing layout_plot(const Plot& p, std::size_t width, std::size_t height, std::string_view name)
{
    check_plot(p, width, height, name);
    const double s = std::sqrt(double(width) * double(height) / (640.0 * 400.0));
    const double title_size = 15 * s, label_size = 13 * s, tick_size = 11 * s, legend_size = 11 * s;
    const Rgb ink{34, 34, 34}, frame_ink{68, 68, 68}, grid_ink{225, 225, 225};

    // Data extent (bands and circles included) -> ticks.
    double x_lo = INFINITY, x_hi = -INFINITY, y_lo = INFINITY, y_hi = -INFINITY;
    auto extend = [&](double x, double y) {
        if (!std::isfinite(x) || !std::isfinite(y)) return;
        x_lo = std::min(x_lo, x), x_hi = std::max(x_hi, x), y_lo = std::min(y_lo, y), y_hi = std::max(y_hi, y);
    };
    for (const Series& se : p.series)
        for (std::size_t i = 0; i < se.x.size(); ++i) {
            const double sd = se.y_std.empty() || !std::isfinite(se.y_std[i]) ? 0 : std::abs(se.y_std[i]);
            extend(se.x[i], se.y[i] - sd);
            extend(se.x[i], se.y[i] + sd);
        }
    for (const Circles& c : p.circles)
        for (std::size_t i = 0; i < c.x.size(); ++i) extend(c.x[i] - c.radius[i], c.y[i] - c.radius[i]), extend(c.x[i] + c.radius[i], c.y[i] + c.radius[i]);
    if (!(x_lo <= x_hi)) x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;
    const bool fx0 = std::isfinite(p.x_min), fx1 = std::isfinite(p.x_max), fy0 = std::isfinite(p.y_min), fy1 = std::isfinite(p.y_max);
    const Ticks xt = nice_ticks(fx0 ? p.x_min : x_lo, fx1 ? p.x_max : x_hi, fx0, fx1);
    const Ticks yt = nice_ticks(fy0 ? p.y_min : y_lo, fy1 ? p.y_max : y_hi, fy0, fy1);

    // Legend entries and size.
    struct Entry {
        std::string label;
        Rgb colour;
        const Series* series = nullptr;
        double alpha = 1;
    };
    std::vector<Entry> entries;
    std::vector<Rgb> series_colour, circle_colour;
    std::size_t next = 0;
    for (const Series& se : p.series) {
        series_colour.push_back(se.colour ? *se.colour : palette[next++ % palette.size()]);
        if (!se.label.empty()) entries.push_back({se.label, series_colour.back(), &se});
    }
    for (const Circles& c : p.circles) {
        circle_colour.push_back(c.colour ? *c.colour : palette[next++ % palette.size()]);
        if (!c.label.empty()) entries.push_back({c.label, circle_colour.back(), nullptr, c.alpha});
    }
    const double row = 1.5 * legend_size, pad = 6 * s, swatch = 22 * s;
    double legend_w = 0;
    for (const Entry& e : entries) legend_w = std::max(legend_w, text_width(e.label, legend_size));
    legend_w += 2 * pad + swatch + 6 * s;
    const double legend_h = double(entries.size()) * row + 2 * pad - 0.4 * legend_size;
    const bool legend_on = !entries.empty() && p.legend != LegendPlace::none;
    const bool outside = legend_on && p.legend == LegendPlace::outside;

    // Margins from what sits in them.
    double ytick_w = 0;
    for (const auto& l : yt.labels) ytick_w = std::max(ytick_w, text_width(l, tick_size));
    const double tick_len = 5 * s;
    const double top = p.title.empty() ? 14 * s : 12 * s + 1.3 * title_size;
    const double left = 10 * s + (p.y_label.empty() ? 0 : 1.3 * label_size) + ytick_w + 4 * s + tick_len;
    const double bottom = tick_len + 4 * s + 1.1 * tick_size + (p.x_label.empty() ? 0 : 6 * s + 1.2 * label_size) + 8 * s;
    const double last_tick_half = xt.labels.empty() ? 0 : text_width(xt.labels.back(), tick_size) / 2;
    const double right = std::max(16 * s, last_tick_half + 6 * s) + (outside ? legend_w + 8 * s : 0);
    double fl = left, ft = top, fr = double(width) - right, fb = double(height) - bottom;
    if (fr - fl < 16 || fb - ft < 16) throw Error("shape", name, "the figure is too small for its labels");
    if (p.equal_aspect) {  // shrink one side so a unit is as long on both axes, and centre the frame
        const double ux = (fr - fl) / (xt.hi - xt.lo), uy = (fb - ft) / (yt.hi - yt.lo), u = std::min(ux, uy);
        const double w = u * (xt.hi - xt.lo), h = u * (yt.hi - yt.lo);
        fl += (fr - fl - w) / 2, fr = fl + w;
        ft += (fb - ft - h) / 2, fb = ft + h;
    }
    auto X = [&](double x) { return fl + (x - xt.lo) / (xt.hi - xt.lo) * (fr - fl); };
    auto Y = [&](double y) { return fb - (y - yt.lo) / (yt.hi - yt.lo) * (fb - ft); };

    Drawing d;
    d.width = width, d.height = height;
    d.clip = {Point{fl, ft}, Point{fr, fb}};
    if (p.grid) {
        for (double v : xt.values) d.line({{X(v), ft}, {X(v), fb}}, grid_ink, s);
        for (double v : yt.values) d.line({{fl, Y(v)}, {fr, Y(v)}}, grid_ink, s);
    }
    for (std::size_t i = 0; i < p.circles.size(); ++i) {
        const Circles& c = p.circles[i];
        const double unit = (fr - fl) / (xt.hi - xt.lo);
        for (std::size_t k = 0; k < c.x.size(); ++k) {
            d.circle({X(c.x[k]), Y(c.y[k])}, c.radius[k] * unit, circle_colour[i], c.alpha);
            d.items.back().clip = true;
        }
    }
    // Bands first, then lines and markers, so no band veils another series' line.
    auto runs = [](const Series& se) {  // index ranges of consecutive finite points
        std::vector<std::pair<std::size_t, std::size_t>> r;
        for (std::size_t i = 0; i < se.x.size();) {
            while (i < se.x.size() && !(std::isfinite(se.x[i]) && std::isfinite(se.y[i]))) ++i;
            std::size_t j = i;
            while (j < se.x.size() && std::isfinite(se.x[j]) && std::isfinite(se.y[j])) ++j;
            if (j > i) r.emplace_back(i, j);
            i = j;
        }
        return r;
    };
    for (std::size_t i = 0; i < p.series.size(); ++i) {
        const Series& se = p.series[i];
        if (se.y_std.empty()) continue;
        for (auto [a, b] : runs(se)) {
            std::vector<Point> poly;
            auto sd = [&](std::size_t k) { return std::isfinite(se.y_std[k]) ? std::abs(se.y_std[k]) : 0.0; };
            for (std::size_t k = a; k < b; ++k) poly.push_back({X(se.x[k]), Y(se.y[k] + sd(k))});
            for (std::size_t k = b; k-- > a;) poly.push_back({X(se.x[k]), Y(se.y[k] - sd(k))});
            if (b - a == 1) poly.insert(poly.begin() + 1, Point{poly[0].x + 0.5, poly[0].y}), poly.push_back({poly[0].x - 0.5, poly.back().y});
            d.polygon(std::move(poly), series_colour[i], 0.25);
            d.items.back().clip = true;
        }
    }
    for (std::size_t i = 0; i < p.series.size(); ++i) {
        const Series& se = p.series[i];
        for (auto [a, b] : runs(se)) {
            if (se.line_width > 0) {
                std::vector<Point> pts;
                for (std::size_t k = a; k < b; ++k) pts.push_back({X(se.x[k]), Y(se.y[k])});
                d.line(std::move(pts), series_colour[i], se.line_width * s);
                d.items.back().clip = true;
            }
            if (se.marker_size > 0)
                for (std::size_t k = a; k < b; ++k) {
                    d.circle({X(se.x[k]), Y(se.y[k])}, se.marker_size * s, series_colour[i]);
                    d.items.back().clip = true;
                }
        }
    }
    // Frame, ticks, tick labels, axis labels, title.
    d.rect({fl, ft}, {fr, fb}, frame_ink, false, s);
    for (std::size_t k = 0; k < xt.values.size(); ++k) {
        const double x = X(xt.values[k]);
        d.line({{x, fb}, {x, fb + tick_len}}, frame_ink, s);
        d.text({x, fb + tick_len + 3 * s + 0.76 * tick_size}, xt.labels[k], tick_size, ink, Anchor::middle);
    }
    for (std::size_t k = 0; k < yt.values.size(); ++k) {
        const double y = Y(yt.values[k]);
        d.line({{fl - tick_len, y}, {fl, y}}, frame_ink, s);
        d.text({fl - tick_len - 3 * s, y + 0.36 * tick_size}, yt.labels[k], tick_size, ink, Anchor::end);
    }
    if (!p.x_label.empty())
        d.text({(fl + fr) / 2, fb + tick_len + 4 * s + 1.1 * tick_size + 6 * s + 0.9 * label_size}, p.x_label, label_size, ink, Anchor::middle);
    if (!p.y_label.empty()) d.text({10 * s + 0.9 * label_size, (ft + fb) / 2}, p.y_label, label_size, ink, Anchor::middle, true);
    if (!p.title.empty()) d.text({(fl + fr) / 2, 8 * s + title_size}, p.title, title_size, ink, Anchor::middle);

    if (p.scale_bar > 0) {
        const double len = p.scale_bar * (fr - fl) / (xt.hi - xt.lo), x0 = fl + 12 * s, y0 = fb - 12 * s;
        d.rect({x0 - 4 * s, y0 - 6 * s - 1.2 * legend_size}, {x0 + len + 4 * s, y0 + 5 * s}, {255, 255, 255}, true, 1, 0.85);
        d.line({{x0, y0}, {x0 + len, y0}}, ink, 2.5 * s);
        d.line({{x0, y0 - 4 * s}, {x0, y0 + 3 * s}}, ink, 1.5 * s);
        d.line({{x0 + len, y0 - 4 * s}, {x0 + len, y0 + 3 * s}}, ink, 1.5 * s);
        d.text({x0 + len / 2, y0 - 6 * s}, p.scale_bar_label, legend_size, ink, Anchor::middle);
    }

    if (legend_on) {
        // The corner whose box covers the fewest data points (segments sampled), as matplotlib's "best".
        const double m = 8 * s;
        const std::array<Point, 4> corners = {Point{fl + m, ft + m}, Point{fr - m - legend_w, ft + m}, Point{fr - m - legend_w, fb - m - legend_h},
                                              Point{fl + m, fb - m - legend_h}};
        std::size_t corner = 0;
        switch (p.legend) {
            case LegendPlace::upper_left: corner = 0; break;
            case LegendPlace::upper_right: corner = 1; break;
            case LegendPlace::lower_right: corner = 2; break;
            case LegendPlace::lower_left: corner = 3; break;
            default: {
                std::array<double, 4> hits{};
                auto count = [&](double px, double py) {
                    for (std::size_t c = 0; c < 4; ++c)
                        if (px >= corners[c].x && px <= corners[c].x + legend_w && py >= corners[c].y && py <= corners[c].y + legend_h) hits[c] += 1;
                };
                for (const Series& se : p.series)
                    for (std::size_t k = 0; k < se.x.size(); ++k) {
                        if (!std::isfinite(se.x[k]) || !std::isfinite(se.y[k])) continue;
                        const double sd = se.y_std.empty() || !std::isfinite(se.y_std[k]) ? 0 : std::abs(se.y_std[k]);
                        for (double dy : {-sd, 0.0, sd}) count(X(se.x[k]), Y(se.y[k] + dy));
                        if (k + 1 < se.x.size() && std::isfinite(se.x[k + 1]) && std::isfinite(se.y[k + 1]))
                            for (int t = 1; t < 16; ++t) count(X(se.x[k] + (se.x[k + 1] - se.x[k]) * t / 16), Y(se.y[k] + (se.y[k + 1] - se.y[k]) * t / 16));
                    }
                for (const Circles& c : p.circles)
                    for (std::size_t k = 0; k < c.x.size(); ++k) count(X(c.x[k]), Y(c.y[k]));
                for (std::size_t c = 1; c < 4; ++c)
                    if (hits[c] < hits[corner]) corner = c;
            }
        }
        const Point o = outside ? Point{fr + 8 * s, ft} : corners[corner];
        d.rect(o, {o.x + legend_w, o.y + legend_h}, {255, 255, 255}, true, 1, 0.9);
        d.rect(o, {o.x + legend_w, o.y + legend_h}, {190, 190, 190}, false, s);
        for (std::size_t i = 0; i < entries.size(); ++i) {
            const Entry& e = entries[i];
            const double cy = o.y + pad + row * double(i) + 0.5 * legend_size, x0 = o.x + pad;
            if (e.series) {
                if (!e.series->y_std.empty()) d.rect({x0, cy - 0.45 * legend_size}, {x0 + swatch, cy + 0.45 * legend_size}, e.colour, true, 1, 0.25);
                if (e.series->line_width > 0) d.line({{x0, cy}, {x0 + swatch, cy}}, e.colour, e.series->line_width * s);
                if (e.series->marker_size > 0) d.circle({x0 + swatch / 2, cy}, e.series->marker_size * s, e.colour);
            } else {
                d.circle({x0 + swatch / 2, cy}, 0.4 * legend_size, e.colour, e.alpha);
            }
            d.text({x0 + swatch + 6 * s, cy + 0.36 * legend_size}, e.label, legend_size, ink);
        }
    }
    return d;
}

}  // namespace detail

inline std::string Plot::svg(std::size_t width, std::size_t height, std::string_view name) const
{
    return detail::to_svg(detail::layout_plot(*this, width, height, name));
}

inline Image8 Plot::render(std::size_t width, std::size_t height, std::string_view name) const
{
    return detail::rasterize(detail::layout_plot(*this, width, height, name), font);
}

}  // namespace parallax::io
