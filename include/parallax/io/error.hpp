// parallax/io/error.hpp: the exception every loader and writer throws.
//
// Messages read "[parallax.io.<id>] <file>: <problem>", with a stable id per kind of failure
// (nlohmann/json's convention), so callers and tests can tell damage kinds apart:
//   try { load_checkpoint(net, "run/ckpt.bin"); } catch (const parallax::io::Error& e) { e.id() == "checksum" }
#pragma once

#include "parallax/config.hpp"

#include <string>
#include <string_view>

namespace parallax::io {

class Error : public parallax::Error {
public:
    Error(std::string_view id, std::string_view file, std::string_view problem)
        : parallax::Error("[parallax.io." + std::string(id) + "] " + std::string(file) + ": " + std::string(problem)),
          id_(id), file_(file) {}
    const std::string& id() const noexcept { return id_; }
    const std::string& file() const noexcept { return file_; }

private:
    std::string id_;
    std::string file_;
};

}  // namespace parallax::io
