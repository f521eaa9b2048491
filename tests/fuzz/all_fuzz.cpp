// tests/fuzz/all_fuzz.cpp: every harness in one program, the target chosen by PARALLAX_FUZZ_TARGET
// (png, json_config, safetensors, checkpoint, kitti_calibration, velodyne, split_file,
// stereo_manifest). One sanitizer build serves scripts/fuzz.sh and the CI smoke: eight separate
// ASan builds of the same headers would cost the CI minutes it does not have. Each harness file also
// builds alone, as its own libFuzzer target or with replay_main.cpp.
//   PARALLAX_FUZZ_TARGET=png build-fuzz/parallax_fuzz -max_total_time=60 corpus/ tests/fuzz/corpus/png
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#define LLVMFuzzerTestOneInput parallax_fuzz_png
#include "png_fuzz.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput parallax_fuzz_json_config
#include "json_config_fuzz.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput parallax_fuzz_safetensors
#include "safetensors_fuzz.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput parallax_fuzz_checkpoint
#include "checkpoint_fuzz.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput parallax_fuzz_kitti_calibration
#include "kitti_calibration_fuzz.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput parallax_fuzz_velodyne
#include "velodyne_fuzz.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput parallax_fuzz_split_file
#include "split_file_fuzz.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput parallax_fuzz_stereo_manifest
#include "stereo_manifest_fuzz.cpp"
#undef LLVMFuzzerTestOneInput

namespace {
using Harness = int (*)(const std::uint8_t*, std::size_t);
struct Target {
    const char* name;
    Harness run;
};
constexpr Target targets[] = {{"png", parallax_fuzz_png},
                              {"json_config", parallax_fuzz_json_config},
                              {"safetensors", parallax_fuzz_safetensors},
                              {"checkpoint", parallax_fuzz_checkpoint},
                              {"kitti_calibration", parallax_fuzz_kitti_calibration},
                              {"velodyne", parallax_fuzz_velodyne},
                              {"split_file", parallax_fuzz_split_file},
                              {"stereo_manifest", parallax_fuzz_stereo_manifest}};

Harness chosen()
{
    const char* want = std::getenv("PARALLAX_FUZZ_TARGET");
    for (const auto& t : targets)
        if (want && std::strcmp(want, t.name) == 0) return t.run;
    std::fprintf(stderr, "parallax fuzz: set PARALLAX_FUZZ_TARGET to one of:");
    for (const auto& t : targets) std::fprintf(stderr, " %s", t.name);
    std::fprintf(stderr, "\n");
    std::exit(2);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    static const Harness run = chosen();
    return run(data, size);
}
