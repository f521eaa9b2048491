// parallax/vision/stereo_folder.hpp: reader of the stereo dataset folder that
// examples/make_stereo_dataset writes (format "parallax-stereo-v1", docs/CONVENTIONS.md).
//
// root/manifest.json, root/<split>/{left,right}/<id>.png (RGB8), root/<split>/depth/<id>.png (16-bit,
// millimetres along the optical axis of the LEFT camera, 0 = none). Depth comes back in metres.
//   parallax::vision::StereoFolder data("runs/sim_stereo");
//   for (std::size_t i : data.indices("test")) { auto s = data.load(i); /* s.left, s.right, s.depth */ }
#pragma once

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
#include <vector>

namespace parallax::vision {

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
        const auto bytes = io::read_file(root_ / "manifest.json");
        nlohmann::json j;
        try {
            j = nlohmann::json::parse(bytes.begin(), bytes.end());
        } catch (const nlohmann::json::exception& e) {
            throw io::Error("format", file, std::string("not valid JSON: ") + e.what());
        }
        try {
            if (j.at("format").get<std::string>() != "parallax-stereo-v1")
                throw io::Error("format", file, "format is '" + j.at("format").get<std::string>() + "', expected 'parallax-stereo-v1'");
            width_ = j.at("width").get<std::size_t>();
            height_ = j.at("height").get<std::size_t>();
            fx_ = j.at("fx").get<double>(), fy_ = j.at("fy").get<double>(), cx_ = j.at("cx").get<double>(), cy_ = j.at("cy").get<double>();
            for (const auto& p : j.at("pairs")) {
                StereoPairInfo info;
                info.split = p.at("split").get<std::string>();
                info.id = p.at("id").get<std::string>();
                info.baseline = p.at("baseline").get<double>();
                if (p.contains("position")) info.position = p.at("position").get<std::array<double, 3>>();
                if (p.contains("quaternion")) info.quaternion = p.at("quaternion").get<std::array<double, 4>>();
                if (info.id.size() != 6 || info.id.find_first_not_of("0123456789") != std::string::npos)
                    throw io::Error("format", file, "pair id '" + info.id + "' is not a 6-digit index");
                if (!(info.baseline > 0)) throw io::Error("format", file, "pair " + info.split + "/" + info.id + " has a non-positive baseline");
                pairs_.push_back(std::move(info));
            }
            for (const auto& [split, n] : j.at("splits").items()) {
                const auto count = n.get<std::size_t>();
                if (indices(split).size() != count)
                    throw io::Error("format", file, "splits says " + std::to_string(count) + " '" + split + "' pairs, pairs lists " + std::to_string(indices(split).size()));
            }
        } catch (const nlohmann::json::exception& e) {
            throw io::Error("format", file, std::string("bad manifest: ") + e.what());
        }
        if (width_ == 0 || height_ == 0 || !(fx_ > 0)) throw io::Error("format", file, "width, height and fx must be positive");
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

    std::filesystem::path root_;
    std::size_t width_ = 0, height_ = 0;
    double fx_ = 0, fy_ = 0, cx_ = 0, cy_ = 0;
    std::vector<StereoPairInfo> pairs_;
};

}  // namespace parallax::vision
