// tests/fuzz/json_config_fuzz.cpp: JSON text into a real config (the view-synthesis trainer's
// options, as examples/train_view_synthesis.cpp nests them), then the effective config must
// round-trip; the same bytes, split at newlines, as command-line overrides.
#include "fuzz.hpp"

#include "parallax/io/json_config.hpp"
#include "parallax/vision/view_synthesis_trainer.hpp"

#include <string>
#include <vector>

namespace {
struct FuzzConfig {
    std::string net = "cnn_ed", out = "results/x";
    std::uint64_t seed = 1;
    std::size_t checkpoint_every = 500;
    int level = -3;
    std::vector<double> baselines{0.5, 1.0};
    parallax::vision::ViewSynthesisTrainOptions train;
    parallax::vision::ViewSynthesisEvalOptions eval;
    template <class V>
    void fields(V& v)
    {
        v("net", net), v("out", out), v("seed", seed), v("checkpoint_every", checkpoint_every), v("level", level);
        v("baselines", baselines), v("train", train), v("eval", eval);
    }
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    using namespace parallax;
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    try {
        FuzzConfig cfg;
        io::apply_json_text(cfg, text, "fuzz.json");
        // What a run writes back must read back as the same config.
        const io::Json once = io::to_json(cfg);
        FuzzConfig again;
        io::apply_json_text(again, once.dump(), "effective");
        if (io::to_json(again) != once) parallax_fuzz::fail("json_config: the effective config does not round-trip");
    } catch (const parallax::Error&) {
    }
    // Overrides, one per line ("--config FILE" is skipped: it would read whatever file the input names).
    std::vector<std::string> words{"prog"};
    for (std::size_t start = 0; start <= text.size() && words.size() < 64;) {
        const std::size_t end = std::min(text.find('\n', start), text.size());
        std::string w(text.substr(start, end - start));
        if (w.find("config") == std::string::npos) words.push_back(std::move(w));
        start = end + 1;
    }
    std::vector<const char*> argv;
    for (const auto& w : words) argv.push_back(w.c_str());
    try {
        FuzzConfig cfg;
        (void)io::apply_command_line(cfg, static_cast<int>(argv.size()), argv.data());
        (void)io::to_json(cfg).dump();  // what save_config writes
    } catch (const parallax::Error&) {
    }
    return 0;
}
