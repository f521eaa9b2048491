#include "parallax/vision/kitti_splits.hpp"

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include <unistd.h>

using namespace parallax::vision;
namespace fs = std::filesystem;

TEST_CASE("kitti splits: the Eigen test split is Monodepth2's 697 frames in file order")
{
    const auto s = eigen_test_split();
    REQUIRE(s.size() == 697);
    CHECK(s.front().line() == "2011_09_26/2011_09_26_drive_0002_sync 0000000069 l");
    CHECK(s[25].line() == "2011_09_26/2011_09_26_drive_0009_sync 0000000000 l");
    CHECK(s.back().line() == "2011_10_03/2011_10_03_drive_0047_sync 0000000768 l");
    std::set<std::string> drives, lines;
    for (const auto& f : s) drives.insert(f.drive), lines.insert(f.line());
    CHECK(drives.size() == 28);
    CHECK(lines.size() == 697);  // no frame twice
}

TEST_CASE("kitti splits: LDI split is SPEC §2's numpy RandomState(0) shuffle")
{
    const auto train = ldi_sequences(LdiSplit::train), val = ldi_sequences(LdiSplit::val), test = ldi_sequences(LdiSplit::test);
    CHECK(train.size() == 20);
    CHECK(val.size() == 4);
    REQUIRE(test.size() == 4);
    CHECK(train.front() == "2011_09_26/2011_09_26_drive_0005_sync");
    CHECK(test[0] == "2011_09_26/2011_09_26_drive_0001_sync");
    CHECK(test[3] == "2011_09_26/2011_09_26_drive_0057_sync");
    CHECK(val[2] == "2011_09_26/2011_09_26_drive_0117_sync");
    CHECK(ldi_excluded({"2011_09_26/2011_09_26_drive_0117_sync", 74, 'l'}));

    // Frames are enumerated from disk; the test drive 0001 is in the fixture, the others are not.
    CHECK_THROWS_AS(ldi_split_frames(fs::path(PARALLAX_TEST_DATA_DIR) / "kitti_tiny", LdiSplit::test), parallax::io::Error);
}

TEST_CASE("kitti splits: split files round-trip, bad lines name the file and line")
{
    const fs::path p = fs::temp_directory_path() / "parallax_split_test.txt";
    {
        std::ofstream o(p);
        o << "2011_09_26/2011_09_26_drive_0002_sync 69 l\n\n2011_09_28/2011_09_28_drive_0002_sync 0000000024 r\n";
    }
    const auto s = read_split_file(p);
    REQUIRE(s.size() == 2);
    CHECK(s[0].frame == 69);
    CHECK(s[1].side == 'r');
    CHECK(s[1].date() == "2011_09_28");
    {
        std::ofstream o(p);
        o << "2011_09_26/2011_09_26_drive_0002_sync 69 l\n2011_09_26/2011_09_26_drive_0002_sync x l\n";
    }
    CHECK_THROWS_WITH_AS(read_split_file(p), doctest::Contains("parallax_split_test.txt: line 2"), parallax::io::Error);
    fs::remove(p);
    CHECK_THROWS_WITH_AS(read_split_file(p), doctest::Contains("cannot open"), parallax::io::Error);
}

// Regressions (issue 18): a frame above 2^32-1 wrapped to a small existing frame, a fourth word was
// ignored, and a drive path could leave the dataset root.
TEST_CASE("kitti splits: out-of-range frames, trailing words and escaping drives name the line")
{
    const fs::path p = fs::temp_directory_path() / ("parallax_split_hostile_" + std::to_string(::getpid()) + ".txt");
    const std::string ok = "2011_09_26/2011_09_26_drive_0002_sync 4294967295 l\n", where = p.filename().string() + ": line 2 is not";
    for (const char* bad : {"2011_09_26/2011_09_26_drive_0002_sync 4294967296 l", "2011_09_26/2011_09_26_drive_0002_sync 18446744073709551685 l",
                            "2011_09_26/2011_09_26_drive_0002_sync 69 l extra", "2011_09_26/2011_09_26_drive_0002_sync +69 l",
                            "2011_09_26/2011_09_26_drive_0002_sync -1 l", "2011_09_26/../../../../etc 69 l", "2011_09_26/a/b 69 l",
                            "/etc/passwd/x/y/z 69 l", "2011_09_26/.. 69 l"}) {
        INFO(bad);
        std::ofstream(p) << ok << bad << "\n";
        CHECK_THROWS_WITH_AS(read_split_file(p), doctest::Contains(where.c_str()), parallax::io::Error);
    }
    std::ofstream(p) << ok;
    const auto s = read_split_file(p);
    REQUIRE(s.size() == 1);
    CHECK(s[0].frame == 4294967295u);  // the largest frame still reads exactly
    fs::remove(p);
}
