// parallax/vision/stereo_folder.hpp: reader of the stereo dataset folder that
// examples/make_stereo_dataset writes (format "parallax-stereo-v1", docs/CONVENTIONS.md).
//
// root/manifest.json, root/<split>/{left,right}/<id>.png (RGB8), root/<split>/depth/<id>.png (16-bit,
// millimetres along the optical axis of the LEFT camera, 0 = none). Depth comes back in metres.
//   parallax::vision::StereoFolder data("runs/sim_stereo");
//   for (std::size_t i : data.indices("test")) { auto s = data.load(i); /* s.left, s.right, s.depth */ }
#pragma once

#include "parallax/io/detail/json_input.hpp"
#include "parallax/io/error.hpp"
#include "parallax/io/png.hpp"
#include "parallax/io/read_file.hpp"
#include "parallax/vision/image.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace parallax::vision {

// The largest image side a manifest may declare (the thesis's largest is 384); with io::png_max_pixels
// it bounds what a manifest can make the readers allocate.
inline constexpr std::size_t stereo_folder_max_side = 16384;

struct StereoPairInfo {
    std::string split, id;
    double baseline = 0;                    // metres; the right camera sits this far along the left camera's +x
    std::array<double, 3> position{};       // left camera, world frame
    std::array<double, 4> quaternion{1, 0, 0, 0};  // (w, x, y, z)
};

struct StereoFolderSample {
    StereoPairInfo info;
    Image<std::uint8_t> left, right;  // (H, W, 3)
    Image<float> depth;               // (H, W) metres, 0 where none; empty unless asked
};

class StereoFolder {
public:
    explicit StereoFolder(std::filesystem::path root) : root_(std::move(root))
    {
        const auto file = (root_ / "manifest.json").string();
        const auto bytes = io::read_file(root_ / "manifest.json", std::uint64_t{1} << 28);
        const auto j = io::detail::parse_json_text(std::string_view(bytes.data(), bytes.size()), file);
        // at() and get<std::string>() throw nlohmann's own exceptions: they become io::Error naming the file.
        try {
            if (!j.is_object()) throw io::Error("format", file, "the manifest is not a JSON object");
            if (const std::string format = text(j.at("format"), file, "format"); format != "parallax-stereo-v1")
                throw io::Error("format", file, "format is '" + format.substr(0, 64) + "', expected 'parallax-stereo-v1'");
            width_ = io::detail::json_integer<std::size_t>(j.at("width"), file, "width");
            height_ = io::detail::json_integer<std::size_t>(j.at("height"), file, "height");
            // Bounded before anything is sized by them: a depth map is width * height floats.
            if (width_ == 0 || height_ == 0 || width_ > stereo_folder_max_side || height_ > stereo_folder_max_side ||
                std::uint64_t{width_} * height_ > io::png_max_pixels)
                throw io::Error("format", file, "image size " + std::to_string(width_) + "x" + std::to_string(height_) + " is outside 1.." +
                                                    std::to_string(stereo_folder_max_side) + " per side and " + std::to_string(io::png_max_pixels) + " pixels");
            fx_ = number(j.at("fx"), file, "fx"), fy_ = number(j.at("fy"), file, "fy"), cx_ = number(j.at("cx"), file, "cx"), cy_ = number(j.at("cy"), file, "cy");
            const auto& pairs = j.at("pairs");
            if (!pairs.is_array()) throw io::Error("format", file, "pairs must be an array");
            for (std::size_t k = 0; k < pairs.size(); ++k) {
                const auto& p = pairs[k];
                const std::string where = "pairs[" + std::to_string(k) + "]";
                if (!p.is_object()) throw io::Error("format", file, where + " must be an object");
                StereoPairInfo info;
                info.split = text(p.at("split"), file, where + ".split");
                info.id = text(p.at("id"), file, where + ".id");
                info.baseline = number(p.at("baseline"), file, where + ".baseline");
                if (p.contains("position")) info.position = numbers<3>(p.at("position"), file, where + ".position");
                if (p.contains("quaternion")) info.quaternion = numbers<4>(p.at("quaternion"), file, where + ".quaternion");
                // The split names a folder under the root: one plain path component, so a manifest
                // cannot point the reader at /etc or ../../elsewhere.
                if (info.split.empty() || info.split == "." || info.split == ".." || info.split.find_first_of("/\\") != std::string::npos ||
                    info.split.find('\0') != std::string::npos)
                    throw io::Error("format", file, where + ".split " + io::detail::json_describe(p.at("split")) +
                                                        " is not a folder name inside the dataset root");
                if (info.id.size() != 6 || info.id.find_first_not_of("0123456789") != std::string::npos)
                    throw io::Error("format", file, "pair id '" + info.id + "' is not a 6-digit index");
                if (!(info.baseline > 0)) throw io::Error("format", file, "pair " + info.split + "/" + info.id + " has a non-positive baseline");
                pairs_.push_back(std::move(info));
            }
            const auto& splits = j.at("splits");
            if (!splits.is_object()) throw io::Error("format", file, "splits must be an object of counts");
            for (const auto& [split, n] : splits.items()) {
                const auto count = io::detail::json_integer<std::size_t>(n, file, "splits." + split);
                if (indices(split).size() != count)
                    throw io::Error("format", file, "splits says " + std::to_string(count) + " '" + split + "' pairs, pairs lists " + std::to_string(indices(split).size()));
            }
        } catch (const nlohmann::json::exception& e) {
            throw io::Error("format", file, "bad manifest: " + io::detail::json_reason(e));
        }
        if (!(fx_ > 0)) throw io::Error("format", file, "fx must be positive");
    }

    const std::filesystem::path& root() const noexcept { return root_; }
    std::size_t size() const noexcept { return pairs_.size(); }
    std::size_t width() const noexcept { return width_; }
    std::size_t height() const noexcept { return height_; }
    double fx() const noexcept { return fx_; }
    double fy() const noexcept { return fy_; }
    double cx() const noexcept { return cx_; }
    double cy() const noexcept { return cy_; }
    const StereoPairInfo& info(std::size_t i) const { return pairs_.at(i); }

    // Indices of the pairs of one split, in manifest order.
    std::vector<std::size_t> indices(const std::string& split) const
    {
        std::vector<std::size_t> out;
        for (std::size_t i = 0; i < pairs_.size(); ++i)
            if (pairs_[i].split == split) out.push_back(i);
        return out;
    }

    std::filesystem::path path(std::size_t i, const char* kind) const
    {
        const auto& p = pairs_.at(i);
        return root_ / p.split / kind / (p.id + ".png");
    }

    StereoFolderSample load(std::size_t i, bool with_depth = true) const
    {
        StereoFolderSample s;
        s.info = pairs_.at(i);
        s.left = rgb(path(i, "left"));
        s.right = rgb(path(i, "right"));
        if (with_depth) {
            const auto file = path(i, "depth");
            const io::Image16 d = io::read_png16(file, 1);
            check_size(d.width, d.height, file);
            s.depth = Image<float>(d.width, d.height, 1);
            for (std::size_t k = 0; k < d.pixels.size(); ++k) s.depth.data()[k] = float(d.pixels[k]) * 1e-3f;
        }
        return s;
    }

private:
    void check_size(std::size_t w, std::size_t h, const std::filesystem::path& file) const
    {
        if (w != width_ || h != height_)
            throw io::Error("shape", file.string(), std::to_string(w) + "x" + std::to_string(h) + " where the manifest says " + std::to_string(width_) + "x" + std::to_string(height_));
    }
    Image<std::uint8_t> rgb(const std::filesystem::path& file) const
    {
        io::Image8 img = io::read_png(file, 3);
        check_size(img.width, img.height, file);
        Image<std::uint8_t> out(img.width, img.height, 3);
        out.pixels() = std::move(img.pixels);
        return out;
    }

    static double number(const io::Json& v, const std::string& file, const std::string& where)
    {
        return io::detail::json_number<double>(v, file, where);
    }
    static std::string text(const io::Json& v, const std::string& file, const std::string& where)
    {
        if (!v.is_string()) throw io::Error("type", file, where + ": expected a string, got " + io::detail::json_describe(v));
        return v.get<std::string>();
    }
    template <std::size_t N>
    static std::array<double, N> numbers(const io::Json& v, const std::string& file, const std::string& where)
    {
        if (!v.is_array() || v.size() != N)
            throw io::Error("type", file, where + ": expected an array of " + std::to_string(N) + " numbers, got " + io::detail::json_describe(v));
        std::array<double, N> out{};
        for (std::size_t i = 0; i < N; ++i) out[i] = number(v[i], file, where + "[" + std::to_string(i) + "]");
        return out;
    }

    std::filesystem::path root_;
    std::size_t width_ = 0, height_ = 0;
    double fx_ = 0, fy_ = 0, cx_ = 0, cy_ = 0;
    std::vector<StereoPairInfo> pairs_;
};

}  // namespace parallax::vision
