#include "parallax/io/png.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <string>

namespace fs = std::filesystem;
using namespace parallax;

namespace {
struct TempDir {
    fs::path path;
    TempDir() : path(fs::temp_directory_path() / ("parallax_png_test_" + std::to_string(::getpid()))) { fs::create_directories(path); }
    ~TempDir() { fs::remove_all(path); }
};
io::Image8 pattern8(std::size_t w, std::size_t h, std::size_t c)
{
    io::Image8 img{w, h, c, std::vector<std::uint8_t>(w * h * c)};
    for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<std::uint8_t>((i * 37 + i / 7) % 256);
    return img;
}
std::vector<char> bytes_of(const fs::path& p) { return io::read_file(p); }
// Damaged copies are written plainly: hundreds of atomic (fsynced) writes would only slow the test.
void put(const fs::path& p, const std::vector<char>& b)
{
    fs::remove(p);  // a fresh inode: ext4 flushes files that are truncated and rewritten (auto_da_alloc)
    std::ofstream(p, std::ios::binary).write(b.data(), static_cast<std::streamsize>(b.size()));
}
std::string error_id(const fs::path& p)
{
    try {
        (void)io::read_png(p);
    } catch (const io::Error& e) {
        CHECK(e.file() == p.string());
        return e.id();
    }
    return "none";
}
}  // namespace

TEST_CASE("png: 8-bit round trip for 1 to 4 channels")
{
    TempDir dir;
    for (std::size_t c = 1; c <= 4; ++c) {
        const auto img = pattern8(13, 7, c);
        const fs::path p = dir.path / ("img" + std::to_string(c) + ".png");
        io::write_png(p, img);
        const auto back = io::read_png(p);
        CHECK(back.width == 13);
        CHECK(back.height == 7);
        CHECK(back.channels == c);
        CHECK(back.pixels == img.pixels);
    }
}

TEST_CASE("png: reads files from an independent encoder (scripts/make_golden_png.py)")
{
    const fs::path data = PARALLAX_TEST_DATA_DIR;
    const auto d = io::read_png16(data / "golden_depth16.png");
    REQUIRE(d.width == 5);
    REQUIRE(d.height == 3);
    REQUIRE(d.channels == 1);
    for (std::size_t y = 0; y < 3; ++y)
        for (std::size_t x = 0; x < 5; ++x) CHECK(d.at(y, x, 0) == (y * 5 + x) * 4099 % 65536);
    const auto rgb = io::read_png(data / "golden_rgb8.png");
    REQUIRE(rgb.channels == 3);
    for (std::size_t y = 0; y < 3; ++y)
        for (std::size_t x = 0; x < 4; ++x)
            for (std::size_t c = 0; c < 3; ++c) CHECK(rgb.at(y, x, c) == (y * 64 + x * 16 + c * 85) % 256);
}

TEST_CASE("png: 16-bit round trip keeps every value and byte order")
{
    TempDir dir;
    for (std::size_t c : {1u, 3u}) {
        io::Image16 img{17, 5, c, std::vector<std::uint16_t>(17 * 5 * c)};
        for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<std::uint16_t>((i * 7919u + 1) % 65536);
        img.pixels[0] = 0;
        img.pixels[1] = 65535;
        img.pixels[2] = 256;  // 0x0100: a swapped byte order would read 1
        const fs::path p = dir.path / "depth.png";
        io::write_png16(p, img);
        const auto back = io::read_png16(p, c);
        CHECK(back.width == 17);
        CHECK(back.height == 5);
        CHECK(back.pixels == img.pixels);
    }
    // An 8-bit file is not a depth map.
    io::write_png(dir.path / "rgb.png", pattern8(4, 4, 1));
    CHECK_THROWS_WITH_AS(io::read_png16(dir.path / "rgb.png"), doctest::Contains("expected a 16-bit PNG"), io::Error);
}

TEST_CASE("png: channel conversion only when asked")
{
    TempDir dir;
    const auto rgba = pattern8(6, 4, 4);
    const auto grey = pattern8(6, 4, 1);
    io::write_png(dir.path / "rgba.png", rgba);
    io::write_png(dir.path / "grey.png", grey);

    const auto rgb = io::read_png(dir.path / "rgba.png", 3);
    REQUIRE(rgb.channels == 3);
    for (std::size_t i = 0; i < 24; ++i)
        for (std::size_t c = 0; c < 3; ++c) CHECK(rgb.pixels[i * 3 + c] == rgba.pixels[i * 4 + c]);
    const auto g3 = io::read_png(dir.path / "grey.png", 3);
    for (std::size_t i = 0; i < 24; ++i)
        for (std::size_t c = 0; c < 3; ++c) CHECK(g3.pixels[i * 3 + c] == grey.pixels[i]);

    try {
        (void)io::read_png(dir.path / "rgba.png", 3, io::Channels::exact);
        FAIL("RGBA read as exact RGB must throw");
    } catch (const io::Error& e) {
        CHECK(e.id() == "shape");
        CHECK(std::string(e.what()).find("rgba.png: expected RGB, the file is RGBA") != std::string::npos);
    }
    Tensor<Shape<4, 6, 3>> t(2);
    CHECK_THROWS_AS(io::read_png_into(dir.path / "grey.png", t, 1), io::Error);
    io::read_png_into(dir.path / "grey.png", t, 1, io::Channels::convert);
    CHECK(t(1, 3, 5, 2) == doctest::Approx(grey.at(3, 5, 0) / 255.0));
    CHECK(t(0, 3, 5, 2) == 0.f);  // the other sample is untouched
}

TEST_CASE("png: float tensors in [0, 1], rounded and clamped")
{
    TempDir dir;
    Tensor<Shape<2, 3, 3>> t(3);
    for (std::size_t i = 0; i < t.sample_size; ++i) t.sample(2)[i] = static_cast<float>(i) / 17.f;
    t(2, 0, 0, 0) = -0.5f;
    t(2, 0, 0, 1) = 1.5f;
    t(2, 0, 0, 2) = std::numeric_limits<float>::quiet_NaN();
    t(2, 1, 2, 0) = 0.5f;  // 127.5 rounds away from zero
    const fs::path p = dir.path / "t.png";
    io::write_png(p, t, 2);
    const auto img = io::read_png(p);
    CHECK(img.at(0, 0, 0) == 0);
    CHECK(img.at(0, 0, 1) == 255);
    CHECK(img.at(0, 0, 2) == 0);
    CHECK(img.at(1, 2, 0) == 128);
    CHECK(img.at(0, 1, 0) == static_cast<int>(std::lround(3.f / 17.f * 255.f)));

    Tensor<Shape<2, 3, 3>, double> back(1);
    io::read_png_into(p, back, 0);
    for (std::size_t i = 3; i < back.sample_size; ++i)
        if (i != 15) CHECK(std::abs(back[i] - static_cast<double>(i) / 17.0) <= 0.5 / 255.0 + 1e-9);

    // Wrong size: the error names the file and both sizes.
    Tensor<Shape<3, 3, 3>> wrong(1);
    CHECK_THROWS_WITH_AS(io::read_png_into(p, wrong), doctest::Contains("t.png: image is 3x2 (WxH), the tensor expects 3x3"), io::Error);

    // 16-bit depth: millimetres in the file, metres in the tensor.
    Tensor<Shape<2, 3, 1>> depth(1);
    for (std::size_t i = 0; i < 6; ++i) depth[i] = 0.25f * static_cast<float>(i);
    depth[5] = 70.f;  // past 65.535 m: clamped
    io::write_png16(dir.path / "d.png", depth, 0, 1e-3f);
    const auto raw = io::read_png16(dir.path / "d.png");
    CHECK(raw.pixels == std::vector<std::uint16_t>{0, 250, 500, 750, 1000, 65535});
    Tensor<Shape<2, 3, 1>> dm(1);
    io::read_png16_into(dir.path / "d.png", dm, 0, 1e-3f);
    CHECK(dm[3] == doctest::Approx(0.75f));
}

TEST_CASE("png: damaged files are rejected with an id, never decoded")
{
    TempDir dir;
    const fs::path good = dir.path / "good.png";
    io::write_png(good, pattern8(16, 16, 3));
    const auto b = bytes_of(good);
    const fs::path bad = dir.path / "bad.png";

    CHECK(error_id(dir.path / "missing.png") == "open");

    // Truncation anywhere: inside the signature, the IHDR, the IDAT, the final IEND.
    for (std::size_t cut : {std::size_t{0}, std::size_t{5}, std::size_t{8}, std::size_t{20}, std::size_t{33}, b.size() / 2, b.size() - 12, b.size() - 1}) {
        put(bad, std::vector<char>(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(cut)));
        INFO("cut at " << cut);
        CHECK(error_id(bad) == "truncated");
    }
    // One flipped bit in every byte after the signature: always caught (CRC, length or header checks).
    std::set<std::string> ids;
    for (std::size_t i = 8; i < b.size(); ++i) {
        auto d = b;
        d[i] = static_cast<char>(d[i] ^ 0x10);
        put(bad, d);
        const std::string id = error_id(bad);
        INFO("flipped byte " << i);
        CHECK((id == "checksum" || id == "truncated" || id == "format"));
        ids.insert(id);
    }
    CHECK(ids.count("checksum") == 1);
    {
        auto d = b;
        d[50] = static_cast<char>(d[50] ^ 1);  // inside the compressed pixels
        put(bad, d);
        CHECK(error_id(bad) == "checksum");
        d = b;
        d[1] = 'X';
        put(bad, d);
        CHECK(error_id(bad) == "format");
    }
    put(bad, std::vector<char>{'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd'});
    CHECK(error_id(bad) == "format");

    // A writer refuses inconsistent images and leaves nothing behind.
    io::Image8 broken{4, 4, 3, std::vector<std::uint8_t>(10)};
    CHECK_THROWS_WITH_AS(io::write_png(dir.path / "broken.png", broken), doctest::Contains("[parallax.io.shape]"), io::Error);
    CHECK(!fs::exists(dir.path / "broken.png"));
}

// Regression (issue 18): an empty file reached memcmp with a null pointer (UB, caught by UBSan).
TEST_CASE("png: an empty file is 'truncated' for every reader, before any byte is compared")
{
    TempDir dir;
    const fs::path empty = dir.path / "empty.png";
    put(empty, {});
    CHECK_THROWS_WITH_AS(io::read_png(empty), doctest::Contains("empty.png: the file is empty"), io::Error);
    CHECK_THROWS_WITH_AS(io::read_png16(empty), doctest::Contains("[parallax.io.truncated]"), io::Error);
    Tensor<Shape<2, 2, 3>> t(1);
    CHECK_THROWS_WITH_AS(io::read_png_into(empty, t), doctest::Contains("the file is empty"), io::Error);
}
