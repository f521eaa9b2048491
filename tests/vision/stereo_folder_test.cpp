#include "parallax/vision/stereo_folder.hpp"

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>

using namespace parallax;
using namespace parallax::vision;
namespace fs = std::filesystem;

namespace {
// Writes a 2-train + 1-test dataset of 6x4 images with known pixels and depth.
fs::path make_dataset(const char* name)
{
    const fs::path root = fs::temp_directory_path() / (std::string("parallax_stereo_folder_") + name);
    fs::remove_all(root);
    for (const char* split : {"train", "test"})
        for (const char* kind : {"left", "right", "depth"}) fs::create_directories(root / split / kind);
    const char* ids[3][2] = {{"train", "000000"}, {"train", "000001"}, {"test", "000000"}};
    for (int k = 0; k < 3; ++k) {
        io::Image8 img{6, 4, 3, std::vector<std::uint8_t>(72)};
        for (std::size_t i = 0; i < 72; ++i) img.pixels[i] = std::uint8_t(i + 10 * std::size_t(k));
        io::write_png(root / ids[k][0] / "left" / (std::string(ids[k][1]) + ".png"), img);
        for (auto& v : img.pixels) v = std::uint8_t(255 - v);
        io::write_png(root / ids[k][0] / "right" / (std::string(ids[k][1]) + ".png"), img);
        io::Image16 d{6, 4, 1, std::vector<std::uint16_t>(24, 0)};
        for (std::size_t i = 1; i < 24; ++i) d.pixels[i] = std::uint16_t(1000 * i + std::size_t(k));
        io::write_png16(root / ids[k][0] / "depth" / (std::string(ids[k][1]) + ".png"), d);
    }
    std::ofstream(root / "manifest.json") << R"({"format": "parallax-stereo-v1", "width": 6, "height": 4, "fx": 3.0, "fy": 3.0, "cx": 3.0, "cy": 2.0,
        "seed": 1, "splits": {"train": 2, "test": 1},
        "pairs": [{"split": "train", "id": "000000", "baseline": 0.5, "position": [1, 2, 3], "quaternion": [1, 0, 0, 0]},
                  {"split": "train", "id": "000001", "baseline": 0.5, "position": [1, 2, 3], "quaternion": [1, 0, 0, 0]},
                  {"split": "test", "id": "000000", "baseline": 1.0, "position": [4, 5, 6], "quaternion": [0, 1, 0, 0]}]})";
    return root;
}
}  // namespace

TEST_CASE("stereo folder: manifest, images and depth in metres")
{
    const fs::path root = make_dataset("ok");
    StereoFolder data(root);
    CHECK(data.size() == 3);
    CHECK(data.width() == 6);
    CHECK(data.fx() == 3.0);
    REQUIRE(data.indices("test").size() == 1);
    const auto s = data.load(data.indices("test")[0]);
    CHECK(s.info.baseline == 1.0);
    CHECK(s.info.position[2] == 6.0);
    CHECK(int(s.left(0, 1, 0)) == 3 + 20);
    CHECK(int(s.right(0, 1, 0)) == 255 - 23);
    CHECK(s.depth(0, 0) == 0.f);
    CHECK(s.depth(1, 0) == doctest::Approx(6.002f));  // pixel 6: 6000 + 2 mm
    fs::remove_all(root);
}

TEST_CASE("stereo folder: bad manifests and files are errors that name the file")
{
    const fs::path root = make_dataset("bad");
    std::ofstream(root / "manifest.json") << R"({"format": "parallax-stereo-v0"})";
    CHECK_THROWS_WITH_AS(StereoFolder{root}, doctest::Contains("manifest.json: format is 'parallax-stereo-v0'"), io::Error);
    std::ofstream(root / "manifest.json") << R"({"format": "parallax-stereo-v1", "width": 6)";
    CHECK_THROWS_WITH_AS(StereoFolder{root}, doctest::Contains("manifest.json: invalid JSON"), io::Error);
    std::ofstream(root / "manifest.json") << R"({"format": "parallax-stereo-v1", "width": 6, "height": 4, "fx": 3.0, "fy": 3.0, "cx": 3.0, "cy": 2.0,
        "splits": {"train": 2}, "pairs": [{"split": "train", "id": "000000", "baseline": 0.5}]})";
    CHECK_THROWS_WITH_AS(StereoFolder{root}, doctest::Contains("splits says 2 'train' pairs"), io::Error);
    std::ofstream(root / "manifest.json") << R"({"format": "parallax-stereo-v1", "width": 7, "height": 4, "fx": 3.0, "fy": 3.0, "cx": 3.0, "cy": 2.0,
        "splits": {"train": 1}, "pairs": [{"split": "train", "id": "000000", "baseline": 0.5}]})";
    StereoFolder wrong_size(root);
    CHECK_THROWS_WITH_AS(wrong_size.load(0), doctest::Contains("000000.png: 6x4 where the manifest says 7x4"), io::Error);
    fs::remove(root / "train" / "left" / "000000.png");
    CHECK_THROWS_WITH_AS(wrong_size.load(0), doctest::Contains("left/000000.png"), io::Error);
    fs::remove_all(root);
}

// Regressions (issue 18): "width": 1e30 was undefined behaviour inside nlohmann's get<std::size_t>(),
// 1e400 escaped as nlohmann's out_of_range, and a split could name a folder outside the root.
TEST_CASE("stereo folder: hostile manifests are io::Errors before anything is sized or opened")
{
    const fs::path root = make_dataset("hostile");
    auto manifest = [&](const std::string& width, const std::string& split) {
        std::ofstream(root / "manifest.json") << R"({"format": "parallax-stereo-v1", "width": )" << width
                                              << R"(, "height": 4, "fx": 3.0, "fy": 3.0, "cx": 3.0, "cy": 2.0, "splits": {)" << split
                                              << R"(: 1}, "pairs": [{"split": )" << split << R"(, "id": "000000", "baseline": 0.5}]})";
    };
    for (const char* w : {"1e30", "-6", "6.5", "\"6\"", "1e19", "100000"}) {
        INFO(w);
        manifest(w, "\"train\"");
        CHECK_THROWS_WITH_AS(StereoFolder{root}, doctest::Contains("manifest.json: "), io::Error);
    }
    manifest("1e30", "\"train\"");
    CHECK_THROWS_WITH_AS(StereoFolder{root}, doctest::Contains("width: expected an integer in [0, "), io::Error);
    manifest("1e400", "\"train\"");
    CHECK_THROWS_WITH_AS(StereoFolder{root}, doctest::Contains("manifest.json: invalid JSON: number overflow"), io::Error);
    for (const char* split : {"\"/etc\"", "\"..\"", "\"../train\"", "\"train/../../x\"", "\"\"", "\".\""}) {
        INFO(split);
        manifest("6", split);
        CHECK_THROWS_WITH_AS(StereoFolder{root}, doctest::Contains("is not a folder name inside the dataset root"), io::Error);
    }
    manifest("6.0", "\"train\"");  // an integral double is an integer
    CHECK(StereoFolder{root}.width() == 6);
    fs::remove_all(root);
}
