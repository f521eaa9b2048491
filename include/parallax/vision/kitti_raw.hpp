// parallax/vision/kitti_raw.hpp: the KITTI raw dataset as the archives unpack it, with ground-truth
// depth from the Velodyne scans projected exactly as Monodepth2's generate_depth_map does.
//
// Layout: root/2011_09_26/{calib_cam_to_cam.txt, calib_velo_to_cam.txt} and
// root/2011_09_26/2011_09_26_drive_0002_sync/{image_02,image_03}/data/0000000069.png,
// .../velodyne_points/data/0000000069.bin (float32 x, y, z, reflectance). Depth is metres along the
// camera axis, (H, W) at the calibration's S_rect size, 0 where no point fell.
//   parallax::vision::KittiRaw kitti("/data/kitti", parallax::vision::eigen_test_split());
//   auto s = kitti.load(0);   // s.left, s.right (RGB8), s.depth (m), s.fx, s.baseline
#pragma once

#include "parallax/io/error.hpp"
#include "parallax/io/png.hpp"
#include "parallax/io/read_file.hpp"
#include "parallax/vision/image.hpp"
#include "parallax/vision/kitti_splits.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

namespace parallax::vision {

// Bounds on what a calibration or scan file may make the readers allocate. KITTI's rectified images
// are 1242 x 375 and a scan is about 120k points (2 MB).
inline constexpr std::size_t kitti_max_image_side = 16384;
inline constexpr std::uint64_t velodyne_max_bytes = std::uint64_t{1} << 28;  // 16M points

// A KITTI calibration text file: "key: v0 v1 ..." per line. Keys whose values are not all numbers
// (calib_time) are skipped, as Monodepth2's read_calib_file keeps them as strings.
inline std::map<std::string, std::vector<double>> read_calib_file(const std::filesystem::path& path)
{
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw io::Error("missing", path.string(), "cannot open the calibration file");
    const auto bytes = io::read_file(path, std::uint64_t{1} << 20);  // KITTI's are 5 KB
    std::istringstream in(std::string(bytes.data(), bytes.size()));
    std::map<std::string, std::vector<double>> out;
    std::string line;
    std::size_t n = 0;
    while (std::getline(in, line)) {
        ++n;
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        const auto colon = line.find(':');
        if (colon == std::string::npos) throw io::Error("format", path.string(), "line " + std::to_string(n) + " has no 'key:'");
        const std::string key = line.substr(0, colon), value = line.substr(colon + 1);
        if (value.find_first_not_of("0123456789.e+- \t\r") != std::string::npos) continue;
        std::istringstream ss(value);
        std::vector<double> v;
        double x;
        while (ss >> x) v.push_back(x);
        if (!ss.eof()) continue;
        out[key] = std::move(v);
    }
    return out;
}

struct KittiCalibration {
    std::array<std::array<double, 4>, 3> p_rect[4];  // P_rect_00 .. P_rect_03 (3x4)
    std::array<double, 9> r_rect_00;                 // rectifying rotation of camera 0 (3x3)
    std::array<double, 9> velo_r;                    // Velodyne -> camera 0 rotation (3x3)
    std::array<double, 3> velo_t;                    // Velodyne -> camera 0 translation (m)
    std::size_t width = 0, height = 0;               // S_rect_02: the rectified image size

    double fx(int cam = 2) const { return p_rect[cam][0][0]; }
    // Distance between the rectified cameras 2 and 3 (about 0.54 m): P_rect[0][3] = -fx * x_offset.
    double baseline() const { return p_rect[2][0][3] / p_rect[2][0][0] - p_rect[3][0][3] / p_rect[3][0][0]; }
};

// Reads calib_cam_to_cam.txt and calib_velo_to_cam.txt from a date folder (root/2011_09_26).
inline KittiCalibration read_kitti_calibration(const std::filesystem::path& date_dir)
{
    const auto cam_file = date_dir / "calib_cam_to_cam.txt", velo_file = date_dir / "calib_velo_to_cam.txt";
    const auto cam = read_calib_file(cam_file), velo = read_calib_file(velo_file);
    auto get = [](const std::map<std::string, std::vector<double>>& m, const std::string& key, std::size_t count, const std::filesystem::path& file) {
        const auto it = m.find(key);
        if (it == m.end()) throw io::Error("missing", file.string(), "no '" + key + "' entry");
        if (it->second.size() != count)
            throw io::Error("format", file.string(), "'" + key + "' has " + std::to_string(it->second.size()) + " numbers, expected " + std::to_string(count));
        return it->second;
    };
    KittiCalibration c;
    for (int k = 0; k < 4; ++k) {
        const auto p = get(cam, "P_rect_0" + std::to_string(k), 12, cam_file);
        for (int r = 0; r < 3; ++r)
            for (int q = 0; q < 4; ++q) c.p_rect[k][std::size_t(r)][std::size_t(q)] = p[std::size_t(r * 4 + q)];
    }
    const auto rr = get(cam, "R_rect_00", 9, cam_file);
    std::copy(rr.begin(), rr.end(), c.r_rect_00.begin());
    const auto s = get(cam, "S_rect_02", 2, cam_file);
    // Checked before the conversion to integers (1e30 would overflow it) and before anything is sized
    // by it (velodyne_depth_map allocates width * height): KITTI's is 1242 x 375.
    for (const double side : s)
        if (!(side >= 1 && side <= double(kitti_max_image_side)) || std::floor(side) != side)
            throw io::Error("format", cam_file.string(), "'S_rect_02' must be a whole width and height in 1.." + std::to_string(kitti_max_image_side));
    c.width = std::size_t(s[0]);
    c.height = std::size_t(s[1]);
    if (std::uint64_t{c.width} * c.height > io::png_max_pixels)
        throw io::Error("format", cam_file.string(), "'S_rect_02' of " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                                                         " is more than the " + std::to_string(io::png_max_pixels) + " pixels a PNG may hold");
    const auto r = get(velo, "R", 9, velo_file), t = get(velo, "T", 3, velo_file);
    std::copy(r.begin(), r.end(), c.velo_r.begin());
    std::copy(t.begin(), t.end(), c.velo_t.begin());
    return c;
}

// A Velodyne scan: N points of (x forward, y left, z up, reflectance) float32.
inline std::vector<float> read_velodyne(const std::filesystem::path& path)
{
    const auto bytes = io::read_file(path, velodyne_max_bytes);
    // No points is no ground truth: an all-zero depth map would silently drop the frame from every metric.
    if (bytes.empty()) throw io::Error("truncated", path.string(), "the scan is empty");
    if (bytes.size() % 16 != 0)
        throw io::Error("format", path.string(), "size " + std::to_string(bytes.size()) + " is not a multiple of 16 bytes (4 float32 per point)");
    std::vector<float> pts(bytes.size() / 4);
    std::memcpy(pts.data(), bytes.data(), bytes.size());  // not empty: neither pointer is null
    return pts;
}

// Monodepth2's generate_depth_map(calib_dir, velo, cam, vel_depth): project with
// P_rect_cam * R_rect_00 * [R|T], keep points in front (x >= 0), round half to even and subtract 1
// (the KITTI devkit's convention), keep the nearest of points that share a pixel. vel_depth = true
// (the thesis) stores the Velodyne x instead of the camera z.
inline Image<float> velodyne_depth_map(const KittiCalibration& c, const std::vector<float>& points, int cam = 2, bool vel_depth = true)
{
    PARALLAX_ASSERT(cam >= 0 && cam <= 3, "parallax::vision::velodyne_depth_map: camera must be 0..3");
    // M = P (3x4) * R_rect (4x4, padded) * [R|T] (4x4)
    double rv[4][4] = {};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) rv[i][j] = c.velo_r[std::size_t(i * 3 + j)];
        rv[i][3] = c.velo_t[std::size_t(i)];
    }
    rv[3][3] = 1;
    double rr[4][4] = {};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) rr[i][j] = c.r_rect_00[std::size_t(i * 3 + j)];
    rr[3][3] = 1;
    double pr[3][4] = {}, m[3][4] = {};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j)
            for (int k = 0; k < 4; ++k) pr[i][j] += c.p_rect[cam][std::size_t(i)][std::size_t(k)] * rr[k][j];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j)
            for (int k = 0; k < 4; ++k) m[i][j] += pr[i][k] * rv[k][j];

    Image<float> depth(c.width, c.height, 1, 0.f);
    std::vector<double> best(c.width * c.height, -1.0);
    for (std::size_t i = 0; i + 3 < points.size(); i += 4) {
        const double x = points[i], y = points[i + 1], z = points[i + 2];
        if (!(x >= 0)) continue;
        const double p0 = m[0][0] * x + m[0][1] * y + m[0][2] * z + m[0][3];
        const double p1 = m[1][0] * x + m[1][1] * y + m[1][2] * z + m[1][3];
        const double p2 = m[2][0] * x + m[2][1] * y + m[2][2] * z + m[2][3];
        const double u = std::nearbyint(p0 / p2) - 1, v = std::nearbyint(p1 / p2) - 1;  // numpy rounds half to even
        if (!(u >= 0 && v >= 0 && u < double(c.width) && v < double(c.height))) continue;
        const double d = vel_depth ? x : p2;
        double& b = best[std::size_t(v) * c.width + std::size_t(u)];
        if (b < 0 || d < b) b = d;
    }
    for (std::size_t i = 0; i < best.size(); ++i) depth.data()[i] = best[i] > 0 ? float(best[i]) : 0.f;
    return depth;
}

namespace detail {
inline std::string kitti_frame_name(std::uint32_t frame)
{
    std::string f = std::to_string(frame);
    return std::string(f.size() < 10 ? 10 - f.size() : 0, '0') + f;
}
inline Image<std::uint8_t> to_vision_image(io::Image8&& img)
{
    Image<std::uint8_t> out(img.width, img.height, img.channels);
    out.pixels() = std::move(img.pixels);
    return out;
}
}  // namespace detail

struct KittiSample {
    KittiFrame frame;
    Image<std::uint8_t> left, right;  // (H, W, 3): image_02 and image_03, whatever the frame's side
    Image<float> depth;               // (H, W) metres for the input camera (2 for side 'l', 3 for 'r'); empty unless asked
    double fx = 0, baseline = 0;      // rectified focal length (px) and stereo baseline (m)
};

class KittiRaw {
public:
    KittiRaw(std::filesystem::path root, std::vector<KittiFrame> frames) : root_(std::move(root)), frames_(std::move(frames)) {}

    std::size_t size() const noexcept { return frames_.size(); }
    const KittiFrame& frame(std::size_t i) const { return frames_.at(i); }
    const std::filesystem::path& root() const noexcept { return root_; }

    // image_0<cam>/data/<frame>.png (the raw archives' format).
    std::filesystem::path image_path(const KittiFrame& f, int cam) const
    {
        return root_ / f.drive / ("image_0" + std::to_string(cam)) / "data" / (detail::kitti_frame_name(f.frame) + ".png");
    }
    std::filesystem::path velodyne_path(const KittiFrame& f) const
    {
        return root_ / f.drive / "velodyne_points" / "data" / (detail::kitti_frame_name(f.frame) + ".bin");
    }
    const KittiCalibration& calibration(const std::string& date) const
    {
        auto it = calib_.find(date);
        if (it == calib_.end()) it = calib_.emplace(date, read_kitti_calibration(root_ / date)).first;
        return it->second;
    }

    KittiSample load(std::size_t i, bool with_depth = true) const
    {
        const KittiFrame& f = frames_.at(i);
        KittiSample s;
        s.frame = f;
        const auto& calib = calibration(f.date());
        s.left = load_rgb(image_path(f, 2));
        s.right = load_rgb(image_path(f, 3));
        if (s.left.width() != s.right.width() || s.left.height() != s.right.height())
            throw io::Error("shape", image_path(f, 3).string(), "size differs from image_02's");
        s.fx = calib.fx(f.side == 'l' ? 2 : 3);
        s.baseline = calib.baseline();
        if (with_depth) {
            s.depth = velodyne_depth_map(calib, read_velodyne(velodyne_path(f)), f.side == 'l' ? 2 : 3, true);
            if (s.depth.width() != s.left.width() || s.depth.height() != s.left.height())
                throw io::Error("shape", (root_ / f.date() / "calib_cam_to_cam.txt").string(), "S_rect_02 does not match the image size");
        }
        return s;
    }

private:
    static Image<std::uint8_t> load_rgb(const std::filesystem::path& p)
    {
        std::error_code ec;
        if (!std::filesystem::exists(p, ec)) {
            auto jpg = p;
            jpg.replace_extension(".jpg");
            if (std::filesystem::exists(jpg, ec))
                throw io::Error("format", jpg.string(), "JPEG frames (Monodepth2's conversion) are not read; use the raw archives' PNG files");
            throw io::Error("missing", p.string(), "no such image");
        }
        return detail::to_vision_image(io::read_png(p, 3));
    }

    std::filesystem::path root_;
    std::vector<KittiFrame> frames_;
    mutable std::map<std::string, KittiCalibration> calib_;
};

}  // namespace parallax::vision
