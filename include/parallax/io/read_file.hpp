// parallax/io/read_file.hpp: a whole file into memory, with the errors every loader reports.
//
// Loaders (PNG, checkpoints, safetensors, JSON configs) read the file once and parse the buffer, so
// a missing file, a directory or an absurd size is reported the same way everywhere ("open", "format").
//   std::vector<char> bytes = parallax::io::read_file("run/ckpt.bin");
#pragma once

#include "parallax/io/error.hpp"

#include <cerrno>
#include <cstdint>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace parallax::io {

// Reads a whole file; `limit` bounds what a damaged or wrong path can make us allocate.
inline std::vector<char> read_file(const std::filesystem::path& path, std::uint64_t limit = std::uint64_t{1} << 36)
{
    const std::string name = path.string();
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw Error("open", name, "cannot open: " + std::error_code(errno, std::generic_category()).message());
    struct ::stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        throw Error("open", name, "not a regular file");
    }
    if (static_cast<std::uint64_t>(st.st_size) > limit) {
        ::close(fd);
        throw Error("format", name, "file of " + std::to_string(st.st_size) + " bytes is larger than the limit of " + std::to_string(limit));
    }
    std::vector<char> out(static_cast<std::size_t>(st.st_size));
    std::size_t got = 0;
    while (got < out.size()) {
        const ::ssize_t n = ::read(fd, out.data() + got, out.size() - got);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            const int err = n < 0 ? errno : 0;
            ::close(fd);
            throw Error("open", name, err ? "reading failed: " + std::error_code(err, std::generic_category()).message() : std::string("the file shrank while being read"));
        }
        got += static_cast<std::size_t>(n);
    }
    ::close(fd);
    return out;
}

}  // namespace parallax::io
