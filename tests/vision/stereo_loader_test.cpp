#include "parallax/vision/stereo_loader.hpp"

#include "parallax/io/png.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

using namespace parallax;
namespace fs = std::filesystem;

namespace {

constexpr std::size_t H = 6, W = 10;

// A folder with 3 train and 2 test pairs; pixel (y, x, c) of pair i is a known byte.
std::uint8_t byte(std::size_t i, bool right, std::size_t y, std::size_t x, std::size_t c)
{
    return std::uint8_t((i * 37 + (right ? 101 : 0) + y * 13 + x * 7 + c * 3) % 256);
}

fs::path make_folder(const char* name)
{
    const fs::path root = fs::temp_directory_path() / name;
    fs::remove_all(root);
    nlohmann::json pairs = nlohmann::json::array();
    const char* splits[] = {"train", "train", "train", "test", "test"};
    std::size_t per_split[2] = {0, 0};
    for (std::size_t i = 0; i < 5; ++i) {
        const std::string split = splits[i];
        char id[8];
        std::snprintf(id, sizeof id, "%06zu", per_split[split == "test"]++);
        for (int side = 0; side < 2; ++side) {
            io::Image8 img{W, H, 3, std::vector<std::uint8_t>(H * W * 3)};
            for (std::size_t y = 0; y < H; ++y)
                for (std::size_t x = 0; x < W; ++x)
                    for (std::size_t c = 0; c < 3; ++c) img.at(y, x, c) = byte(i, side == 1, y, x, c);
            fs::create_directories(root / split / (side ? "right" : "left"));
            io::write_png(root / split / (side ? "right" : "left") / (std::string(id) + ".png"), img);
        }
        pairs.push_back({{"split", split}, {"id", id}, {"baseline", 0.5}});
    }
    const nlohmann::json m = {{"format", "parallax-stereo-v1"}, {"width", W}, {"height", H}, {"fx", 5.0}, {"fy", 5.0},
                              {"cx", 5.0}, {"cy", 3.0}, {"seed", 1}, {"splits", {{"train", 3}, {"test", 2}}}, {"pairs", pairs}};
    std::ofstream(root / "manifest.json") << m.dump();
    return root;
}

}  // namespace

TEST_CASE("StereoLoader: a split's pairs as [0,1] tensors, decoded or cached")
{
    const fs::path root = make_folder("parallax_stereo_loader_test");
    const vision::StereoFolder folder(root);
    ThreadPool pool(2);
    for (bool cache : {false, true}) {
        const vision::StereoLoader<H, W> test(folder, "test", cache, &pool);
        REQUIRE(test.size() == 2);
        CHECK(test.name(1) == "test/000001");
        Tensor<Shape<H, W, 3>> l, r;
        const std::size_t ks[] = {1, 0, 1};
        test.load_batch(ks, l, r, &pool);
        REQUIRE(l.batch() == 3);
        for (std::size_t b = 0; b < 3; ++b)
            for (std::size_t y = 0; y < H; ++y)
                for (std::size_t x = 0; x < W; ++x)
                    for (std::size_t c = 0; c < 3; ++c) {
                        const std::size_t i = 3 + ks[b];  // test pairs follow the 3 train pairs in the manifest
                        CHECK(l(b, y, x, c) == float(byte(i, false, y, x, c)) / 255.f);
                        CHECK(r(b, y, x, c) == float(byte(i, true, y, x, c)) / 255.f);
                    }
    }
    fs::remove_all(root);
}

TEST_CASE("StereoLoader: wrong size, empty split and bad images are io::Errors naming the file")
{
    const fs::path root = make_folder("parallax_stereo_loader_bad");
    const vision::StereoFolder folder(root);
    auto message = [](auto&& f) {
        try {
            f();
        } catch (const io::Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const std::string wrong = message([&] { vision::StereoLoader<W, H> l(folder, "train"); });
    CHECK(wrong.find("manifest.json") != std::string::npos);
    CHECK(wrong.find("10x6") != std::string::npos);
    CHECK(message([&] { vision::StereoLoader<H, W> l(folder, "val"); }).find("no pairs") != std::string::npos);

    const vision::StereoLoader<H, W> train(folder, "train");
    std::ofstream(root / "train" / "right" / "000002.png") << "not a png";
    fs::remove(root / "train" / "left" / "000001.png");
    Tensor<Shape<H, W, 3>> l(1), r(1);
    CHECK(message([&] { train.load(2, l, r, 0); }).find("000002.png") != std::string::npos);
    CHECK(message([&] { train.load(1, l, r, 0); }).find("000001.png") != std::string::npos);
    ThreadPool pool(2);
    const std::size_t ks[] = {0, 1};
    CHECK(message([&] { train.load_batch(ks, l, r, &pool); }).find("000001.png") != std::string::npos);  // from a worker, too
    using Loader = vision::StereoLoader<H, W>;
    CHECK_THROWS_AS(Loader(folder, "train", /*cache=*/true), io::Error);
    fs::remove_all(root);
}
