// tests/fuzz/kitti_calibration_fuzz.cpp: vision::read_kitti_calibration on a date folder whose
// calib_cam_to_cam.txt is the input up to its first NUL byte and calib_velo_to_cam.txt the rest;
// a small enough calibration then projects a few points (vision::velodyne_depth_map).
#include "fuzz.hpp"

#include "parallax/vision/kitti_raw.hpp"

#include <algorithm>
#include <cstring>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    using namespace parallax;
    static const auto dir = [] {
        auto d = parallax_fuzz::scratch_dir() / "2011_09_26";
        std::filesystem::create_directories(d);
        return d;
    }();
    const char* b = reinterpret_cast<const char*>(data);
    const std::size_t cut = static_cast<std::size_t>(std::find(b, b + size, '\0') - b);
    parallax_fuzz::put_file(dir / "calib_cam_to_cam.txt", b, cut);
    parallax_fuzz::put_file(dir / "calib_velo_to_cam.txt", b + std::min(cut + 1, size), size - std::min(cut + 1, size));
    try {
        const vision::KittiCalibration c = vision::read_kitti_calibration(dir);
        if (c.width == 0 || c.height == 0) parallax_fuzz::fail("kitti: a calibration of zero size was accepted");
        if (c.width * c.height <= 4096) {
            const std::vector<float> points = {5, 0, 0, 1, 10, 1, -1, 1, 0.1f, 0, 0, 1, 1e30f, -1e30f, 0, 1};
            const auto depth = vision::velodyne_depth_map(c, points, 2, c.width % 2 == 0);
            if (depth.width() != c.width || depth.height() != c.height) parallax_fuzz::fail("kitti: the depth map has the wrong size");
            (void)c.baseline();
        }
    } catch (const parallax::Error&) {
    }
    return 0;
}
