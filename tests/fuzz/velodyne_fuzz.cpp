// tests/fuzz/velodyne_fuzz.cpp: vision::read_velodyne, then the points projected with the fixture's
// calibration (tests/data/kitti_tiny) as KittiRaw::load does.
#include "fuzz.hpp"

#include "parallax/vision/kitti_raw.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    using namespace parallax;
    static const auto path = parallax_fuzz::scratch_dir() / "0000000000.bin";
    static const vision::KittiCalibration calib = vision::read_kitti_calibration(std::filesystem::path(PARALLAX_TEST_DATA_DIR) / "kitti_tiny" / "2011_09_26");
    parallax_fuzz::put_file(path, data, size);
    try {
        const std::vector<float> points = vision::read_velodyne(path);
        if (points.size() * 4 != size) parallax_fuzz::fail("velodyne: the point count does not match the file size");
        for (const int cam : {2, 3}) {
            const auto depth = vision::velodyne_depth_map(calib, points, cam, cam == 2);
            for (std::size_t i = 0; i < depth.size(); ++i)
                if (!(depth.data()[i] >= 0)) parallax_fuzz::fail("velodyne: a negative or NaN depth");
        }
    } catch (const parallax::Error&) {
    }
    return 0;
}
