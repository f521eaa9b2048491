#include "parallax/io/plot.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

namespace fs = std::filesystem;
using namespace parallax;

namespace {

// A tag's attribute, from the SVG text (the writer quotes every attribute with ").
std::string attr(const std::string& tag, const std::string& name)
{
    const auto p = tag.find(" " + name + "=\"");
    if (p == std::string::npos) return {};
    const auto a = p + name.size() + 3;
    return tag.substr(a, tag.find('"', a) - a);
}
double num(const std::string& tag, const std::string& name) { return std::stod(attr(tag, name)); }

// Every element `<kind ...>`; for text, the content follows in `content`.
struct Element {
    std::string tag, content;
};
std::vector<Element> elements(const std::string& svg, const std::string& kind)
{
    std::vector<Element> out;
    for (std::size_t p = svg.find("<" + kind + " "); p != std::string::npos; p = svg.find("<" + kind + " ", p + 1)) {
        const auto end = svg.find('>', p);
        Element e{svg.substr(p, end - p + 1), {}};
        if (kind == "text") e.content = svg.substr(end + 1, svg.find("</text>", end) - end - 1);
        out.push_back(e);
    }
    return out;
}
std::vector<std::pair<double, double>> points(const std::string& tag)
{
    std::vector<std::pair<double, double>> pts;
    const std::string s = attr(tag, "points");
    for (std::size_t p = 0; p < s.size();) {
        const auto comma = s.find(',', p), space = s.find(' ', comma);
        pts.emplace_back(std::stod(s.substr(p, comma - p)), std::stod(s.substr(comma + 1, space - comma - 1)));
        p = space == std::string::npos ? s.size() : space + 1;
    }
    return pts;
}

struct Frame {
    double l, t, r, b;
};
// The plot frame is the clip rectangle the data is drawn into.
Frame frame_of(const std::string& svg)
{
    const auto clip = svg.find("<clipPath");
    REQUIRE(clip != std::string::npos);
    const auto rect = elements(svg.substr(clip), "rect").at(0).tag;
    const double x = num(rect, "x"), y = num(rect, "y");
    return {x, y, x + num(rect, "width"), y + num(rect, "height")};
}

const Element* find_text(const std::vector<Element>& texts, const std::string& content)
{
    for (const auto& t : texts)
        if (t.content == content) return &t;
    return nullptr;
}

// x = y from 0 to 10 in red with a band of +-1, and a blue series broken by a NaN.
io::Plot sample_plot()
{
    io::Plot p{.title = "Learning curve", .x_label = "steps", .y_label = "progress (%)", .y_min = 0, .y_max = 10};
    p.legend = io::LegendPlace::lower_right;
    p.add_series({.label = "alpha", .x = {0, 5, 10}, .y = {0, 5, 10}, .y_std = {1, 1, 1}, .colour = io::Rgb{200, 0, 0}});
    p.add_series({.label = "beta", .x = {1, 2, 3}, .y = {1, NAN, 3}, .colour = io::Rgb{0, 0, 200}, .marker_size = 3});
    return p;
}

bool near(const std::uint8_t* px, io::Rgb c, int tol)
{
    return std::abs(px[0] - c.r) <= tol && std::abs(px[1] - c.g) <= tol && std::abs(px[2] - c.b) <= tol;
}
const std::uint8_t* pixel(const io::Image8& img, double x, double y)
{
    return &img.pixels[(std::size_t(y) * img.width + std::size_t(x)) * 3];
}
// Dark (text-coloured) pixels in a box.
int dark(const io::Image8& img, double x0, double y0, double x1, double y1)
{
    int n = 0;
    for (std::size_t y = std::size_t(std::max(0.0, y0)); y < std::size_t(std::min(double(img.height), y1)); ++y)
        for (std::size_t x = std::size_t(std::max(0.0, x0)); x < std::size_t(std::min(double(img.width), x1)); ++x)
            n += img.at(y, x, 0) + img.at(y, x, 1) + img.at(y, x, 2) < 300;
    return n;
}

}  // namespace

TEST_CASE("nice ticks: 1, 2, 2.5 or 5 times a power of ten, widened to cover the data")
{
    auto t = io::detail::nice_ticks(0, 10);
    CHECK(t.labels == std::vector<std::string>{"0", "2", "4", "6", "8", "10"});
    CHECK(t.lo == 0);
    CHECK(t.hi == 10);
    t = io::detail::nice_ticks(0, 0.87);
    CHECK(t.labels == std::vector<std::string>{"0.0", "0.2", "0.4", "0.6", "0.8", "1.0"});
    CHECK(t.hi == doctest::Approx(1.0));
    t = io::detail::nice_ticks(0, 6144);  // steps 1000 waste less than 2000 (0..8000)
    CHECK(t.labels == std::vector<std::string>{"0", "1000", "2000", "3000", "4000", "5000", "6000", "7000"});
    t = io::detail::nice_ticks(0, 1e6);
    CHECK(t.labels == std::vector<std::string>{"0", "200k", "400k", "600k", "800k", "1M"});
    t = io::detail::nice_ticks(0, 1.5e6);
    CHECK(t.labels == std::vector<std::string>{"0", "250k", "500k", "750k", "1M", "1.25M", "1.5M"});
    t = io::detail::nice_ticks(-3.2, 4.1);
    CHECK(t.labels == std::vector<std::string>{"-4", "-2", "0", "2", "4", "6"});
    t = io::detail::nice_ticks(0.05, 0.95, true, true);  // fixed ends stay, ticks fall inside
    CHECK(t.lo == 0.05);
    CHECK(t.hi == 0.95);
    CHECK(t.labels.front() == "0.2");
    CHECK(t.labels.back() == "0.8");
    t = io::detail::nice_ticks(5, 5);  // one value: a range around it
    CHECK(t.lo < 5);
    CHECK(t.hi > 5);
    CHECK(t.values.size() >= 4);
}

TEST_CASE("SVG: series, band, ticks, labels, title and legend land where they should")
{
    const std::string svg = sample_plot().svg(640, 400);
    REQUIRE(svg.rfind("<?xml", 0) == 0);
    const Frame f = frame_of(svg);
    CHECK(f.l > 30);  // room for the y label and tick numbers
    CHECK(f.b < 400 - 30);
    CHECK(f.t > 15);  // room for the title

    // The red line runs corner to corner of the frame (x 0..10 and y 0..10 both fill it).
    std::vector<std::vector<std::pair<double, double>>> red, blue;
    for (const auto& e : elements(svg, "polyline")) {
        if (attr(e.tag, "stroke") == "#c80000" && attr(e.tag, "stroke-width") == "2.00") red.push_back(points(e.tag));
        if (attr(e.tag, "stroke") == "#0000c8" && attr(e.tag, "stroke-width") == "2.00") blue.push_back(points(e.tag));
    }
    REQUIRE(red.size() == 2);  // the plot's line, then the legend swatch
    REQUIRE(red[0].size() == 3);
    CHECK(red[0][0].first == doctest::Approx(f.l).epsilon(1e-4));
    CHECK(red[0][0].second == doctest::Approx(f.b).epsilon(1e-4));
    CHECK(red[0][1].first == doctest::Approx((f.l + f.r) / 2).epsilon(1e-4));
    CHECK(red[0][1].second == doctest::Approx((f.t + f.b) / 2).epsilon(1e-4));
    CHECK(red[0][2].first == doctest::Approx(f.r).epsilon(1e-4));
    CHECK(red[0][2].second == doctest::Approx(f.t).epsilon(1e-4));
    // The NaN breaks the blue line in two: (1, 1) alone, then (3, 3).
    REQUIRE(blue.size() == 3);
    CHECK(blue[0].size() == 1);
    CHECK(blue[1].size() == 1);
    CHECK(blue[1][0].first == doctest::Approx(f.l + 0.3 * (f.r - f.l)).epsilon(1e-4));

    // The band: y + std along the top, y - std back along the bottom, translucent.
    bool band = false;
    for (const auto& e : elements(svg, "polygon")) {
        if (attr(e.tag, "fill") != "#c80000") continue;
        band = true;
        CHECK(attr(e.tag, "fill-opacity") == "0.25");
        const auto pts = points(e.tag);
        REQUIRE(pts.size() == 6);
        CHECK(pts[0].second == doctest::Approx(f.b - 0.1 * (f.b - f.t)).epsilon(1e-4));  // y = 0 + 1
        CHECK(pts[5].second == doctest::Approx(f.b + 0.1 * (f.b - f.t)).epsilon(1e-4));  // y = 0 - 1 (clipped to the frame)
    }
    CHECK(band);

    const auto texts = elements(svg, "text");
    const Element* title = find_text(texts, "Learning curve");
    REQUIRE(title);
    CHECK(num(title->tag, "x") == doctest::Approx((f.l + f.r) / 2));
    CHECK(num(title->tag, "y") < f.t);
    const Element* xl = find_text(texts, "steps");
    REQUIRE(xl);
    CHECK(num(xl->tag, "y") > f.b + 20);
    const Element* yl = find_text(texts, "progress (%)");
    REQUIRE(yl);
    CHECK(num(yl->tag, "x") < f.l - 20);
    CHECK(attr(yl->tag, "transform").find("rotate(-90") == 0);
    CHECK(find_text(texts, "alpha"));
    CHECK(find_text(texts, "beta"));

    // Tick numbers 0, 2, ..., 10 under the x axis at even spacing, and beside the y axis.
    std::vector<double> xs, ys;
    for (const auto& t : texts) {
        if (t.content.empty() || t.content.find_first_not_of("0123456789") != std::string::npos) continue;
        const double v = std::stod(t.content);
        if (num(t.tag, "y") > f.b && attr(t.tag, "text-anchor") == "middle") {
            CHECK(num(t.tag, "x") == doctest::Approx(f.l + v / 10 * (f.r - f.l)).epsilon(1e-4));
            xs.push_back(v);
        } else if (num(t.tag, "x") < f.l && attr(t.tag, "text-anchor") == "end") {
            const double tick_y = f.b - v / 10 * (f.b - f.t);
            CHECK(std::abs(num(t.tag, "y") - tick_y) < 6);  // the baseline a little under the tick, centring the digits
            ys.push_back(v);
        }
    }
    CHECK(xs == std::vector<double>{0, 2, 4, 6, 8, 10});
    CHECK(ys == std::vector<double>{0, 2, 4, 6, 8, 10});
    // Text is escaped.
    io::Plot q{.title = "a < b & \"c\""};
    CHECK(q.svg().find("a &lt; b &amp; &quot;c&quot;") != std::string::npos);
}

TEST_CASE("PNG: the series colour on its line, the band beside it, text where the title goes")
{
    const io::Plot p = sample_plot();
    const Frame f = frame_of(p.svg(640, 400));  // the two back ends share one layout
    const auto img = p.render(640, 400);
    REQUIRE(img.width == 640);
    REQUIRE(img.height == 400);
    REQUIRE(img.channels == 3);
    auto X = [&](double x) { return f.l + x / 10 * (f.r - f.l); };
    auto Y = [&](double y) { return f.b - y / 10 * (f.b - f.t); };
    CHECK(near(pixel(img, X(5), Y(5)), {200, 0, 0}, 12));
    CHECK(near(pixel(img, X(7), Y(7)), {200, 0, 0}, 12));
    // Inside the band, away from the line and the grid: a quarter of red over white.
    CHECK(near(pixel(img, X(5), Y(5.6)), {241, 191, 191}, 3));
    CHECK(near(pixel(img, X(1), Y(9)), {255, 255, 255}, 0));  // empty upper left
    CHECK(near(pixel(img, X(3), Y(3) - 0.5), {0, 0, 200}, 40));  // the marker of the blue series
    // The title: dark pixels above the frame, centred; none in the same strip far to the left.
    const double tw = io::detail::text_width("Learning curve", 15);
    const double cx = (f.l + f.r) / 2;
    const bool font = fs::exists(io::detail::default_font);
    if (font) {
        CHECK(dark(img, cx - tw / 2, 0, cx + tw / 2, f.t) > 100);
        CHECK(dark(img, f.l - 40, f.t + 40, f.l - 8, f.b - 40) > 20);  // y tick numbers
    } else {
        MESSAGE("DejaVu Sans is missing: text pixels are not checked (install fonts-dejavu-core)");
    }
    CHECK(dark(img, 0, 0, cx - tw / 2 - 10, f.t - 8) == 0);

    SUBCASE("without the font the PNG is still drawn, without text")
    {
        io::Plot q = p;
        q.font = "/nonexistent/parallax-font.ttf";
        const auto bare = q.render(640, 400);
        CHECK(dark(bare, cx - tw / 2, 0, cx + tw / 2, f.t) == 0);
        CHECK(near(pixel(bare, X(5), Y(5)), {200, 0, 0}, 12));
    }
}

TEST_CASE("maps: equal aspect, circles in data units, a scale bar")
{
    io::Plot p{.title = "top view", .x_label = "x (m)", .y_label = "y (m)", .x_min = 0, .x_max = 40, .y_min = 0, .y_max = 10};
    p.equal_aspect = true;
    p.scale_bar = 5;
    p.scale_bar_label = "5 m";
    p.add_circles({.label = "obstacles", .x = {20}, .y = {5}, .radius = {2}, .colour = io::Rgb{10, 200, 10}});
    const std::string svg = p.svg(640, 400);
    const Frame f = frame_of(svg);
    CHECK((f.r - f.l) / (f.b - f.t) == doctest::Approx(4.0).epsilon(1e-3));
    const double unit = (f.r - f.l) / 40;
    bool circle = false;
    for (const auto& c : elements(svg, "circle"))
        if (attr(c.tag, "fill") == "#0ac80a" && num(c.tag, "r") > 5) {
            circle = true;
            CHECK(num(c.tag, "r") == doctest::Approx(2 * unit).epsilon(1e-3));
            CHECK(num(c.tag, "cx") == doctest::Approx(f.l + 20 * unit).epsilon(1e-3));
            CHECK(num(c.tag, "cy") == doctest::Approx(f.b - 5 * unit).epsilon(1e-3));
        }
    CHECK(circle);
    bool bar = false;
    for (const auto& e : elements(svg, "polyline")) {
        const auto pts = points(e.tag);
        if (pts.size() == 2 && pts[0].second == pts[1].second && attr(e.tag, "stroke-width") == "2.50") {
            bar = true;
            CHECK(pts[1].first - pts[0].first == doctest::Approx(5 * unit).epsilon(1e-3));
        }
    }
    CHECK(bar);
    CHECK(find_text(elements(svg, "text"), "5 m"));
    CHECK(find_text(elements(svg, "text"), "obstacles"));
    const auto img = p.render(640, 400);
    CHECK(near(pixel(img, f.l + 20 * unit, f.b - 5 * unit), {10, 200, 10}, 2));
}

TEST_CASE("files: written whole, bad input names the file")
{
    const fs::path dir = fs::temp_directory_path() / ("parallax_plot_test_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const io::Plot p = sample_plot();
    p.write_svg(dir / "a.svg");
    p.write_png(dir / "a.png");
    const auto back = io::read_png(dir / "a.png");
    CHECK(back.width == 1280);
    CHECK(back.height == 800);
    const auto svg = io::read_file(dir / "a.svg");
    CHECK(std::string(svg.begin(), svg.end()) == p.svg());

    io::Plot bad{.title = "t"};
    bad.add_series({.label = "short", .x = {1, 2, 3}, .y = {1, 2}});
    try {
        bad.write_svg(dir / "bad.svg");
        FAIL("a series with 3 x and 2 y values was written");
    } catch (const io::Error& e) {
        CHECK(e.id() == "shape");
        CHECK(std::string(e.what()).find("bad.svg") != std::string::npos);
        CHECK(std::string(e.what()).find("'short'") != std::string::npos);
    }
    CHECK(!fs::exists(dir / "bad.svg"));
    CHECK_THROWS_AS(p.render(10, 10), io::Error);
    fs::remove_all(dir);
}
