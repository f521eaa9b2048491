// tests/fuzz/fuzz.hpp: what every fuzz harness shares (issue 18).
//
// A harness defines LLVMFuzzerTestOneInput(data, size): it hands the bytes to one loader and
// accepts only two outcomes, a result or a parallax::Error. Anything else (another exception, a
// crash, a sanitizer report, a broken round trip) is a finding. Built with
// `clang++ -fsanitize=fuzzer,address,undefined` it is a libFuzzer target; built with replay_main.cpp
// instead it replays files and folders (a corpus and the regressions) without libFuzzer.
// Loaders that take a path get the bytes through a scratch file on a RAM disk where there is one.
#pragma once

#include "parallax/config.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>

#include <fcntl.h>
#include <unistd.h>

namespace parallax_fuzz {

// A folder private to this process (libFuzzer's -jobs run several at once).
inline const std::filesystem::path& scratch_dir()
{
    static const std::filesystem::path dir = [] {
        std::error_code ec;
        const std::filesystem::path base = std::filesystem::is_directory("/dev/shm", ec) ? std::filesystem::path("/dev/shm") : std::filesystem::temp_directory_path();
        auto d = base / ("parallax_fuzz_" + std::to_string(::getpid()));
        std::filesystem::create_directories(d);
        std::atexit([] {
            std::error_code rm;
            std::filesystem::remove_all(scratch_dir(), rm);
        });
        return d;
    }();
    return dir;
}

// Writes bytes plainly (an atomic, fsynced write per input would dominate the run).
inline void put_file(const std::filesystem::path& p, const void* data, std::size_t size)
{
    const int fd = ::open(p.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) std::abort();
    const char* b = static_cast<const char*>(data);
    while (size > 0) {
        const ::ssize_t n = ::write(fd, b, size);
        if (n <= 0) std::abort();
        b += n;
        size -= static_cast<std::size_t>(n);
    }
    ::close(fd);
}

// A finding that is not a crash by itself (a round trip that does not hold): report and abort, so
// libFuzzer saves the input.
[[noreturn]] inline void fail(const char* what)
{
    std::fprintf(stderr, "parallax fuzz: %s\n", what);
    std::abort();
}

}  // namespace parallax_fuzz

