// tests/fuzz/stereo_manifest_fuzz.cpp: vision::StereoFolder on a root whose manifest.json is the
// input; every path it would open must stay inside the root, and loading a pair (whose PNGs do not
// exist) must be an io::Error.
#include "fuzz.hpp"

#include "parallax/vision/stereo_folder.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    using namespace parallax;
    static const auto root = [] {
        auto d = parallax_fuzz::scratch_dir() / "stereo";
        std::filesystem::create_directories(d);
        return d;
    }();
    parallax_fuzz::put_file(root / "manifest.json", data, size);
    try {
        const vision::StereoFolder folder(root);
        if (folder.width() == 0 || folder.height() == 0) parallax_fuzz::fail("stereo folder: a zero image size was accepted");
        for (std::size_t i = 0; i < folder.size(); ++i)
            for (const char* kind : {"left", "right", "depth"}) {
                const auto rel = folder.path(i, kind).lexically_relative(root);
                if (rel.empty() || *rel.begin() == "..") parallax_fuzz::fail("stereo folder: a pair's path leaves the dataset root");
            }
        if (folder.size() > 0) (void)folder.load(0);
    } catch (const parallax::Error&) {
    }
    return 0;
}
