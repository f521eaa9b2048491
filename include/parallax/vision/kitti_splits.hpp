// parallax/vision/kitti_splits.hpp: the KITTI raw splits the thesis evaluates on (SPEC §2).
//
// Eigen test split: the 697 frames of Monodepth2's splits/eigen/test_files.txt, shipped here in file
// order as (drive, frames) runs; the LDI (Tulsiani et al. 2018) split: 28 city sequences shuffled by
// numpy RandomState(0) into 20 train / 4 val / 4 test (scripts/make_ldi_split.py reproduces it);
// and a reader for Monodepth2-format split files ("2011_09_26/2011_09_26_drive_0002_sync 69 l").
//   for (const auto& f : parallax::vision::eigen_test_split()) load(f.drive, f.frame);
//   auto test_drives = parallax::vision::ldi_sequences(parallax::vision::LdiSplit::test);
#pragma once

#include "parallax/io/error.hpp"
#include "parallax/io/read_file.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace parallax::vision {

struct KittiFrame {
    std::string drive;       // "2011_09_26/2011_09_26_drive_0002_sync": date folder / drive folder
    std::uint32_t frame = 0; // index of the image in image_02/data (10-digit file name)
    char side = 'l';         // 'l': image_02 is the input; 'r': image_03

    std::string date() const { return drive.substr(0, 10); }
    std::string line() const
    {
        std::string f = std::to_string(frame);
        return drive + " " + std::string(10 - std::min<std::size_t>(10, f.size()), '0') + f + " " + side;
    }
};

namespace detail {
struct SplitRun {
    const char* drive;  // "2011_09_26_drive_0002"
    std::initializer_list<std::uint32_t> frames;
};
inline std::string sync_path(std::string_view seq) { return std::string(seq.substr(0, 10)) + "/" + std::string(seq) + "_sync"; }

// A frame index as written in split files and file names: decimal digits only, at most 2^32-1 (a
// larger number must not wrap to a small, existing frame). False if the text is not one.
inline bool parse_frame_index(std::string_view text, std::uint32_t& out) noexcept
{
    if (text.empty() || text.size() > 10 || text.find_first_not_of("0123456789") != std::string_view::npos) return false;
    std::uint64_t v = 0;
    for (const char c : text) v = v * 10 + std::uint64_t(c - '0');
    if (v > 0xFFFFFFFFu) return false;
    out = std::uint32_t(v);
    return true;
}

// "<date>/<drive>": exactly two plain path components under the dataset root, the first the
// 10-character date. Anything else (absolute, "..", more levels) could name a file outside the root.
inline bool is_drive_path(std::string_view d) noexcept
{
    if (d.size() < 12 || d[10] != '/') return false;
    const std::string_view date = d.substr(0, 10), drive = d.substr(11);
    auto plain = [](std::string_view c) { return !c.empty() && c != "." && c != ".." && c.find_first_of("/\\") == std::string_view::npos; };
    return plain(date) && plain(drive);
}
}  // namespace detail

// Monodepth2's splits/eigen/test_files.txt, in its order (every line's side is 'l').
inline std::vector<KittiFrame> eigen_test_split()
{
    static const detail::SplitRun runs[] = {
        {"2011_09_26_drive_0002", {69, 54, 42, 57, 30, 27, 12, 75, 36, 33, 15, 72, 3, 39, 9, 51, 60, 21, 0, 24, 45, 18, 48, 6, 63}},
        {"2011_09_26_drive_0009", {0, 16, 32, 48, 64, 80, 96, 112, 128, 144, 160, 176, 196, 212, 228, 244, 260, 276, 292, 308, 324, 340, 356, 372, 388}},
        {"2011_09_26_drive_0013", {90, 50, 110, 115, 60, 105, 125, 20, 140, 85, 70, 80, 65, 95, 130, 100, 10, 30, 0, 135, 40, 5, 120, 45, 35}},
        {"2011_09_26_drive_0020", {3, 69, 57, 12, 72, 18, 63, 0, 84, 15, 66, 6, 48, 60, 9, 33, 21, 75, 27, 45, 78, 36, 51, 54, 42}},
        {"2011_09_26_drive_0023", {18, 90, 126, 378, 36, 288, 198, 450, 144, 72, 252, 180, 432, 396, 54, 468, 306, 108, 162, 342, 270, 414, 216, 360, 324}},
        {"2011_09_26_drive_0027", {77, 35, 91, 112, 7, 175, 42, 98, 133, 161, 14, 126, 168, 70, 84, 140, 49, 0, 182, 147, 56, 63, 21, 119, 28}},
        {"2011_09_26_drive_0029", {380, 394, 324, 0, 268, 366, 296, 14, 28, 182, 168, 196, 140, 84, 56, 112, 352, 126, 70, 310, 154, 98, 408, 42, 338}},
        {"2011_09_26_drive_0036", {0, 128, 192, 32, 352, 608, 224, 576, 672, 64, 448, 704, 640, 512, 768, 160, 416, 480, 800, 288, 544, 96, 384, 256, 320}},
        {"2011_09_26_drive_0046", {0, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50, 55, 60, 65, 70, 75, 80, 85, 90, 95, 100, 105, 110, 115, 120}},
        {"2011_09_26_drive_0048", {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21}},
        {"2011_09_26_drive_0052", {46, 14, 36, 28, 26, 50, 40, 8, 16, 44, 18, 32, 42, 10, 20, 48, 52, 6, 30, 12, 38, 0, 2, 4, 22}},
        {"2011_09_26_drive_0056", {11, 33, 242, 253, 286, 154, 99, 220, 22, 77, 187, 143, 66, 176, 110, 275, 264, 198, 55, 88, 121, 209, 165, 231, 44}},
        {"2011_09_26_drive_0059", {56, 0, 344, 358, 316, 238, 98, 112, 28, 14, 330, 154, 42, 302, 182, 288, 140, 274, 224, 372, 196, 126, 84, 210, 70}},
        {"2011_09_26_drive_0064", {528, 308, 44, 352, 66, 0, 506, 176, 22, 242, 462, 418, 110, 440, 396, 154, 374, 88, 286, 550, 264, 220, 330, 484, 198}},
        {"2011_09_26_drive_0084", {283, 361, 270, 127, 205, 218, 153, 335, 192, 348, 101, 49, 179, 140, 374, 322, 309, 244, 62, 257, 88, 114, 75, 296, 231}},
        {"2011_09_26_drive_0086", {7, 196, 439, 169, 115, 34, 304, 331, 277, 520, 682, 628, 88, 601, 574, 223, 655, 358, 412, 142, 385, 61, 493, 466, 250}},
        {"2011_09_26_drive_0093", {0, 16, 32, 48, 64, 80, 96, 112, 128, 144, 160, 176, 192, 208, 224, 240, 256, 305, 321, 337, 353, 369, 385, 401, 417}},
        {"2011_09_26_drive_0096", {0, 19, 38, 57, 76, 95, 114, 133, 152, 171, 190, 209, 228, 247, 266, 285, 304, 323, 342, 361, 380, 399, 418, 437, 456}},
        {"2011_09_26_drive_0101", {692, 930, 760, 896, 284, 148, 522, 794, 624, 726, 216, 318, 488, 590, 454, 862, 386, 352, 420, 658, 828, 556, 114, 182, 80}},
        {"2011_09_26_drive_0106", {15, 35, 43, 51, 59, 67, 75, 83, 91, 99, 107, 115, 123, 131, 139, 147, 155, 163, 171, 179, 187, 195, 203, 211, 219}},
        {"2011_09_26_drive_0117", {312, 494, 104, 130, 156, 182, 598, 416, 364, 26, 78, 572, 468, 260, 624, 234, 442, 390, 546, 286, 0, 338, 208, 650, 52}},
        {"2011_09_28_drive_0002", {24, 21, 36, 0, 51, 18, 33, 90, 45, 54, 12, 39, 9, 3, 30, 78, 60, 48, 84, 81, 6, 57, 72, 87, 63}},
        {"2011_09_29_drive_0071", {252, 540, 1054, 36, 360, 807, 879, 288, 771, 0, 216, 951, 324, 432, 504, 576, 108, 180, 72, 612, 915, 735, 144, 396, 468}},
        {"2011_09_30_drive_0016", {132, 11, 154, 22, 242, 198, 176, 231, 275, 220, 88, 143, 55, 33, 187, 110, 44, 77, 66, 0, 165, 264, 253, 209, 121}},
        {"2011_09_30_drive_0018", {107, 2247, 1391, 535, 1819, 1177, 428, 1926, 749, 1284, 2140, 1605, 1498, 642, 2740, 2419, 856, 2526, 1712, 1070, 0, 2033, 214, 963, 2633}},
        {"2011_09_30_drive_0027", {533, 1040, 82, 205, 835, 451, 164, 794, 328, 615, 917, 369, 287, 123, 876, 410, 492, 958, 656, 0, 753, 574, 1081, 41, 246}},
        {"2011_10_03_drive_0027", {2906, 2544, 362, 4535, 734, 1096, 4173, 543, 1277, 4354, 1458, 1820, 3449, 3268, 915, 2363, 2725, 181, 1639, 3992, 3087, 2001, 3811, 3630, 0}},
        {"2011_10_03_drive_0047", {96, 800, 320, 576, 0, 480, 640, 32, 384, 160, 704, 736, 672, 64, 288, 352, 512, 544, 608, 128, 224, 416, 192, 448, 768}},
    };
    std::vector<KittiFrame> out;
    out.reserve(697);
    for (const auto& r : runs)
        for (std::uint32_t f : r.frames) out.push_back({detail::sync_path(r.drive), f, 'l'});
    return out;
}

enum class LdiSplit { train, val, test };

// Drive folders ("2011_09_26/2011_09_26_drive_0005_sync") of one LDI split, in the shuffled order.
inline std::vector<std::string> ldi_sequences(LdiSplit split)
{
    static const char* const train[] = {"2011_09_26_drive_0005", "2011_09_26_drive_0113", "2011_09_26_drive_0060", "2011_09_26_drive_0093",
                                        "2011_09_26_drive_0013", "2011_09_26_drive_0056", "2011_09_28_drive_0001", "2011_09_26_drive_0059",
                                        "2011_09_26_drive_0104", "2011_09_28_drive_0002", "2011_09_26_drive_0091", "2011_09_26_drive_0002",
                                        "2011_09_26_drive_0051", "2011_09_29_drive_0071", "2011_09_29_drive_0026", "2011_09_26_drive_0018",
                                        "2011_09_26_drive_0014", "2011_09_26_drive_0011", "2011_09_26_drive_0095", "2011_09_26_drive_0096"};
    static const char* const val[] = {"2011_09_26_drive_0048", "2011_09_26_drive_0017", "2011_09_26_drive_0117", "2011_09_26_drive_0009"};
    static const char* const test[] = {"2011_09_26_drive_0001", "2011_09_26_drive_0106", "2011_09_26_drive_0084", "2011_09_26_drive_0057"};
    std::vector<std::string> out;
    auto add = [&](const auto& list) {
        for (const char* s : list) out.push_back(detail::sync_path(s));
    };
    if (split == LdiSplit::train) add(train);
    else if (split == LdiSplit::val) add(val);
    else add(test);
    return out;
}

// The frame the thesis code leaves out of the LDI split.
inline bool ldi_excluded(const KittiFrame& f) { return f.drive == "2011_09_26/2011_09_26_drive_0117_sync" && f.frame == 74; }

// Every frame of an LDI split found on disk under root (image_02/data/*.png or *.jpg, sorted by
// number; the thesis walks the folder unsorted), minus the excluded frame. A missing drive is an error.
inline std::vector<KittiFrame> ldi_split_frames(const std::filesystem::path& root, LdiSplit split)
{
    std::vector<KittiFrame> out;
    for (const auto& drive : ldi_sequences(split)) {
        const auto dir = root / drive / "image_02" / "data";
        std::error_code ec;
        if (!std::filesystem::is_directory(dir, ec)) throw io::Error("missing", dir.string(), "no such folder: the KITTI raw drive of the LDI split is not there");
        std::vector<std::uint32_t> frames;
        for (const auto& e : std::filesystem::directory_iterator(dir)) {
            const auto ext = e.path().extension().string();
            if (ext != ".png" && ext != ".jpg") continue;
            const auto stem = e.path().stem().string();
            std::uint32_t frame = 0;
            if (stem.size() != 10 || !detail::parse_frame_index(stem, frame)) continue;
            frames.push_back(frame);
        }
        std::sort(frames.begin(), frames.end());
        for (auto f : frames) {
            KittiFrame k{drive, f, 'l'};
            if (!ldi_excluded(k)) out.push_back(std::move(k));
        }
    }
    return out;
}

// A Monodepth2-format split file: one "<date>/<drive>_sync <frame> <l|r>" per line, exactly three
// words (a fourth is an error, not ignored), the frame a decimal index below 2^32.
inline std::vector<KittiFrame> read_split_file(const std::filesystem::path& path)
{
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw io::Error("open", path.string(), "cannot open the split file");
    const auto bytes = io::read_file(path, std::uint64_t{1} << 28);  // Eigen's test split is 30 KB
    std::istringstream in(std::string(bytes.data(), bytes.size()));
    std::vector<KittiFrame> out;
    std::string line;
    std::size_t n = 0;
    while (std::getline(in, line)) {
        ++n;
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        std::istringstream ss(line);
        KittiFrame f;
        std::string frame, side, extra;
        const bool three = static_cast<bool>(ss >> f.drive >> frame >> side) && !(ss >> extra);
        if (!three || !detail::parse_frame_index(frame, f.frame) || (side != "l" && side != "r") || !detail::is_drive_path(f.drive))
            throw io::Error("format", path.string(), "line " + std::to_string(n) + " is not '<date>/<drive>_sync <frame> <l|r>' with a frame below 2^32: '" +
                                                         line.substr(0, 200) + "'");
        f.side = side[0];
        out.push_back(std::move(f));
    }
    return out;
}

}  // namespace parallax::vision
