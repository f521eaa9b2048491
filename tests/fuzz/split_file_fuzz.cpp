// tests/fuzz/split_file_fuzz.cpp: vision::read_split_file; what it accepts must write back (KittiFrame::line)
// and read again as the same frames, and every drive must stay inside the dataset root.
#include "fuzz.hpp"

#include "parallax/vision/kitti_splits.hpp"

#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    using namespace parallax;
    static const auto path = parallax_fuzz::scratch_dir() / "split.txt", again = parallax_fuzz::scratch_dir() / "split_again.txt";
    parallax_fuzz::put_file(path, data, size);
    try {
        const auto frames = vision::read_split_file(path);
        std::string text;
        for (const auto& f : frames) {
            const auto rel = (std::filesystem::path("/root") / f.drive).lexically_normal().lexically_relative("/root");
            if (rel.empty() || *rel.begin() == ".." || *rel.begin() == ".") parallax_fuzz::fail("split file: a drive leaves the dataset root");
            text += f.line() + "\n";
        }
        parallax_fuzz::put_file(again, text.data(), text.size());
        const auto back = vision::read_split_file(again);
        bool same = back.size() == frames.size();
        for (std::size_t i = 0; same && i < frames.size(); ++i)
            same = back[i].drive == frames[i].drive && back[i].frame == frames[i].frame && back[i].side == frames[i].side;
        if (!same) parallax_fuzz::fail("split file: the frames do not round-trip through KittiFrame::line()");
    } catch (const parallax::Error&) {
    }
    return 0;
}
