#include "parallax/io/image_grid.hpp"

#include <doctest/doctest.h>

#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

namespace fs = std::filesystem;
using namespace parallax;

namespace {
// 2x2 RGB: red, green / blue, white.
io::Image8 quad()
{
    return {2, 2, 3, {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255}};
}
std::array<int, 3> px(const io::Image8& img, std::size_t x, std::size_t y)
{
    return {img.at(y, x, 0), img.at(y, x, 1), img.at(y, x, 2)};
}
int dark(const io::Image8& img, std::size_t x0, std::size_t y0, std::size_t x1, std::size_t y1)
{
    int n = 0;
    for (std::size_t y = y0; y < y1; ++y)
        for (std::size_t x = x0; x < x1; ++x) n += img.at(y, x, 0) + img.at(y, x, 1) + img.at(y, x, 2) < 300;
    return n;
}
// Plain base64 decoding, the inverse of what the SVG embeds.
std::vector<char> unbase64(const std::string& s)
{
    const std::string abc = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::vector<char> out;
    unsigned v = 0;
    int bits = 0;
    for (char c : s) {
        if (c == '=') break;
        v = (v << 6) | unsigned(abc.find(c));
        bits += 6;
        if (bits >= 8) bits -= 8, out.push_back(char((v >> bits) & 0xFF));
    }
    return out;
}
}  // namespace

TEST_CASE("base64 as RFC 4648 writes it")
{
    const unsigned char man[] = {'M', 'a', 'n'};
    CHECK(io::detail::base64(man, 3) == "TWFu");
    CHECK(io::detail::base64(man, 2) == "TWE=");
    CHECK(io::detail::base64(man, 1) == "TQ==");
}

TEST_CASE("PNG: nearest-neighbour upscaling, cells row by row, captions under their images")
{
    io::ImageGrid g{.columns = 2, .scale = 16};
    g.add(quad(), "ab");
    g.add(quad(), "cd");
    g.add(io::Image8{2, 2, 1, {0, 100, 200, 255}});  // grey, no caption: its row has no caption line
    const auto img = g.render();
    // 10 px gaps; cells 32x32; a caption line of 1.5 x 14 px under the first row only.
    CHECK(img.width == 10 + 2 * (32 + 10));
    CHECK(img.height == 10 + (32 + 21 + 10) + (32 + 10));
    // The first image at (10, 10): each source pixel a 16x16 block.
    CHECK(px(img, 10, 10) == std::array<int, 3>{255, 0, 0});
    CHECK(px(img, 25, 25) == std::array<int, 3>{255, 0, 0});
    CHECK(px(img, 26, 10) == std::array<int, 3>{0, 255, 0});
    CHECK(px(img, 10, 26) == std::array<int, 3>{0, 0, 255});
    CHECK(px(img, 41, 41) == std::array<int, 3>{255, 255, 255});
    CHECK(px(img, 9, 9) == std::array<int, 3>{255, 255, 255});  // the gap
    // The second at (52, 10), the grey one at (10, 73), replicated to RGB.
    CHECK(px(img, 52, 10) == std::array<int, 3>{255, 0, 0});
    CHECK(px(img, 51, 10) == std::array<int, 3>{255, 255, 255});
    CHECK(px(img, 10, 73) == std::array<int, 3>{0, 0, 0});
    CHECK(px(img, 26, 73) == std::array<int, 3>{100, 100, 100});
    CHECK(px(img, 10, 89) == std::array<int, 3>{200, 200, 200});
    if (fs::exists(io::detail::default_font)) CHECK(dark(img, 0, 42, 52, 63) > 10);  // "ab" under the first image
    io::ImageGrid bare = g;
    bare.font = "/nonexistent/parallax-font.ttf";
    const auto no_text = bare.render();
    CHECK(dark(no_text, 0, 42, 52, 63) == 0);
    CHECK(px(no_text, 26, 10) == std::array<int, 3>{0, 255, 0});
    // A caption wider than its image widens the cell instead of being cut off.
    io::ImageGrid wide{.scale = 1};
    wide.add(quad(), "a caption far wider than two pixels");
    CHECK(wide.render().width > 150);
}

TEST_CASE("SVG: the images embedded at their upscaled size, drawn pixelated, captions as text")
{
    io::ImageGrid g{.title = "epoch 1", .columns = 3, .scale = 4};
    g.add(quad(), "left");
    g.add(quad(), "right & depth");
    const std::string svg = g.svg();
    CHECK(svg.find(">epoch 1</text>") != std::string::npos);
    CHECK(svg.find(">left</text>") != std::string::npos);
    CHECK(svg.find(">right &amp; depth</text>") != std::string::npos);
    const auto p = svg.find("<image ");
    REQUIRE(p != std::string::npos);
    const std::string tag = svg.substr(p, svg.find('>', p) - p);
    CHECK(tag.find("width=\"8.00\" height=\"8.00\"") != std::string::npos);
    CHECK(tag.find("image-rendering:pixelated") != std::string::npos);
    const std::string marker = "data:image/png;base64,";
    const auto b = tag.find(marker) + marker.size();
    const auto png = unbase64(tag.substr(b, tag.find('"', b) - b));
    const fs::path dir = fs::temp_directory_path() / ("parallax_grid_test_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    {
        std::FILE* f = std::fopen((dir / "embedded.png").c_str(), "wb");
        REQUIRE(f);
        std::fwrite(png.data(), 1, png.size(), f);
        std::fclose(f);
    }
    const auto back = io::read_png(dir / "embedded.png");
    CHECK(back.width == 2);
    CHECK(back.pixels == quad().pixels);
    g.write_svg(dir / "g.svg");
    g.write_png(dir / "g.png");
    CHECK(io::read_png(dir / "g.png").width == g.render().width);

    io::ImageGrid empty;
    CHECK_THROWS_AS(empty.write_png(dir / "empty.png"), io::Error);
    io::ImageGrid broken;
    broken.add(io::Image8{4, 4, 3, std::vector<std::uint8_t>(5)}, "broken");
    try {
        broken.write_png(dir / "broken.png");
        FAIL("an image with 5 values for 4x4x3 was drawn");
    } catch (const io::Error& e) {
        CHECK(std::string(e.what()).find("broken.png") != std::string::npos);
    }
    fs::remove_all(dir);
}
