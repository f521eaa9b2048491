// Test helper: the cases of tests/data/vision_metrics_golden.json (scripts/make_golden_metrics.py).
#pragma once

#include "parallax/vision/image.hpp"

#include <nlohmann/json.hpp>

#include <fstream>
#include <string>
#include <vector>

struct GoldenImageCase {
    std::string name;
    parallax::vision::Image<float> pred, target;
    double psnr, ssim;
};

inline std::vector<GoldenImageCase> load_golden_image_cases()
{
    std::ifstream f(std::string(PARALLAX_TEST_DATA_DIR) + "/vision_metrics_golden.json");
    const auto j = nlohmann::json::parse(f);
    std::vector<GoldenImageCase> out;
    for (const auto& c : j.at("cases")) {
        const std::size_t h = c.at("height"), w = c.at("width"), ch = c.at("channels");
        GoldenImageCase g{c.at("name"), {w, h, ch}, {w, h, ch}, c.at("psnr"), c.at("ssim")};
        const auto& t = c.at("target_u8");
        const auto& q = c.at("pred_q50000");
        for (std::size_t i = 0; i < w * h * ch; ++i) {
            g.target.data()[i] = float(t[i].get<int>()) / 255.f;
            g.pred.data()[i] = float(q[i].get<int>()) / 50000.f;
        }
        out.push_back(std::move(g));
    }
    return out;
}
