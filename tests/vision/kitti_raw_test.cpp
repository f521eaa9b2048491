#include "parallax/vision/kitti_raw.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

using namespace parallax::vision;
namespace fs = std::filesystem;

namespace {
const fs::path root = fs::path(PARALLAX_TEST_DATA_DIR) / "kitti_tiny";

// A scratch copy of the fixture that a test may damage.
fs::path scratch_copy(const char* name)
{
    const fs::path dir = fs::temp_directory_path() / (std::string("parallax_kitti_") + name);
    fs::remove_all(dir);
    fs::copy(root, dir, fs::copy_options::recursive);
    return dir;
}
}  // namespace

TEST_CASE("kitti: calibration files parse, baseline and focal length follow from P_rect")
{
    const auto c = read_kitti_calibration(root / "2011_09_26");
    CHECK(c.width == 32);
    CHECK(c.height == 12);
    CHECK(c.fx() == doctest::Approx(7.215377));
    // (0.4485728 - (-3.395242)) / 7.215377 = 0.5327 m
    CHECK(c.baseline() == doctest::Approx((4.485728e-01 + 3.395242) / 7.215377));
    CHECK(c.velo_t[2] == doctest::Approx(-2.717806e-01));
}

TEST_CASE("kitti: Velodyne depth equals Monodepth2's generate_depth_map (numpy golden)")
{
    std::ifstream f(fs::path(PARALLAX_TEST_DATA_DIR) / "kitti_tiny_depth.json");
    const auto golden = nlohmann::json::parse(f);
    KittiRaw kitti(root, {{"2011_09_26/2011_09_26_drive_0001_sync", 0, 'l'}, {"2011_09_26/2011_09_26_drive_0001_sync", 5, 'r'}});
    for (std::size_t i = 0; i < 2; ++i) {
        const auto s = kitti.load(i);
        const std::string key = std::to_string(s.frame.frame) + (s.frame.side == 'l' ? "_cam2" : "_cam3");
        INFO(key);
        REQUIRE(s.left.width() == 32);
        REQUIRE(s.left.channels() == 3);
        REQUIRE(s.depth.width() == 32);
        Image<float> want(32, 12, 1, 0.f);
        for (const auto& p : golden.at("maps").at(key)) want(p[0].get<std::size_t>(), p[1].get<std::size_t>()) = p[2].get<float>();
        std::size_t diff = 0, nonzero = 0;
        for (std::size_t k = 0; k < want.size(); ++k) {
            diff += std::abs(want.data()[k] - s.depth.data()[k]) > 1e-5f;
            nonzero += want.data()[k] > 0;
        }
        CHECK(nonzero > 50);
        CHECK(diff == 0);
    }
}

TEST_CASE("kitti: missing and malformed files are errors that name the file")
{
    KittiRaw missing(root, {{"2011_09_26/2011_09_26_drive_0001_sync", 7, 'l'}});
    CHECK_THROWS_WITH_AS(missing.load(0), doctest::Contains("0000000007.png"), parallax::io::Error);

    const fs::path dir = scratch_copy("bad");
    {
        std::ofstream(dir / "2011_09_26" / "calib_cam_to_cam.txt") << "P_rect_02: 1 2 3\n";
        KittiRaw k(dir, {{"2011_09_26/2011_09_26_drive_0001_sync", 0, 'l'}});
        CHECK_THROWS_WITH_AS(k.load(0), doctest::Contains("calib_cam_to_cam.txt: no 'P_rect_00' entry"), parallax::io::Error);
    }
    {
        fs::copy_file(root / "2011_09_26" / "calib_cam_to_cam.txt", dir / "2011_09_26" / "calib_cam_to_cam.txt", fs::copy_options::overwrite_existing);
        const auto velo = dir / "2011_09_26" / "2011_09_26_drive_0001_sync" / "velodyne_points" / "data" / "0000000000.bin";
        fs::resize_file(velo, fs::file_size(velo) - 3);
        KittiRaw k(dir, {{"2011_09_26/2011_09_26_drive_0001_sync", 0, 'l'}});
        CHECK_THROWS_WITH_AS(k.load(0), doctest::Contains("0000000000.bin: size"), parallax::io::Error);
        CHECK_NOTHROW(k.load(0, false));  // images alone still load
    }
    {
        std::ofstream(dir / "2011_09_26" / "calib_velo_to_cam.txt") << "R: 1 0 0 0 1 0 0 0 1\nT: 0 0\n";
        KittiRaw k(dir, {{"2011_09_26/2011_09_26_drive_0001_sync", 5, 'l'}});
        CHECK_THROWS_WITH_AS(k.load(0), doctest::Contains("'T' has 2 numbers, expected 3"), parallax::io::Error);
    }
    fs::remove_all(dir);
}

// Regressions (issue 18): S_rect_02 is bounded before it is converted or sized anything (1e30
// overflowed the conversion, 99999x99999 allocated 80 GB); an empty scan reached memcpy with null
// pointers and would have been an all-zero depth map.
TEST_CASE("kitti: absurd S_rect_02 sizes and empty scans are refused before any allocation")
{
    const fs::path dir = scratch_copy("hostile");
    const fs::path cam = dir / "2011_09_26" / "calib_cam_to_cam.txt";
    std::string good;
    {
        std::ifstream in(root / "2011_09_26" / "calib_cam_to_cam.txt");
        for (std::string line; std::getline(in, line);)
            if (line.rfind("S_rect_02:", 0) != 0) good += line + "\n";
    }
    for (const char* size : {"1e30 1e30", "1e19 375", "99999 99999", "16384 16384", "1242.5 375", "0 375", "-5 375"}) {
        INFO(size);
        std::ofstream(cam) << good << "S_rect_02: " << size << "\n";
        CHECK_THROWS_WITH_AS(read_kitti_calibration(dir / "2011_09_26"), doctest::Contains("calib_cam_to_cam.txt: 'S_rect_02'"), parallax::io::Error);
    }
    std::ofstream(cam) << good << "S_rect_02: 3.200000e+01 1.200000e+01\n";
    CHECK(read_kitti_calibration(dir / "2011_09_26").width == 32);

    const auto velo = dir / "2011_09_26" / "2011_09_26_drive_0001_sync" / "velodyne_points" / "data" / "0000000000.bin";
    std::ofstream(velo, std::ios::trunc).close();
    CHECK_THROWS_WITH_AS(read_velodyne(velo), doctest::Contains("0000000000.bin: the scan is empty"), parallax::io::Error);
    fs::remove_all(dir);
}
