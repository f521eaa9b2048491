// tests/fuzz/checkpoint_fuzz.cpp: io::load_checkpoint into a small net and an Adam-shaped optimizer
// state. The checksum would stop almost every mutation at the door, so when the first byte is odd the
// rest is resealed first (declared size and FNV-1a rewritten): the parser behind it is fuzzed too.
#include "fuzz.hpp"

#include "parallax/io/checkpoint.hpp"
#include "parallax/layers/linear.hpp"
#include "parallax/nets/sequential.hpp"

#include <cstring>
#include <span>
#include <vector>

namespace {
using CheckpointNet = parallax::SequentialLayer<parallax::Shape<4>, float, parallax::Linear<3>, parallax::Linear<2>>;

struct CheckpointOptimizer {  // the visit_state interface of optim/ (moments and a step counter)
    std::vector<float> exp_avg = std::vector<float>(23), exp_avg_sq = std::vector<float>(23);
    std::uint64_t step = 0;
    template <class F>
    void visit_state(F&& f)
    {
        f("exp_avg", std::span<float>(exp_avg));
        f("exp_avg_sq", std::span<float>(exp_avg_sq));
        f("step", std::span<std::uint64_t>(&step, 1));
    }
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    using namespace parallax;
    static const auto path = parallax_fuzz::scratch_dir() / "input.ckpt";
    std::vector<char> file(reinterpret_cast<const char*>(data), reinterpret_cast<const char*>(data) + size);
    if (!file.empty() && (file[0] & 1) != 0) {
        file.erase(file.begin());
        if (file.size() >= io::checkpoint_header_size + 8) {
            const std::uint64_t n = file.size();
            std::memcpy(file.data() + 16, &n, 8);
            const std::uint64_t h = io::detail::fnv1a64(file.data(), file.size() - 8);
            std::memcpy(file.data() + file.size() - 8, &h, 8);
        }
    }
    parallax_fuzz::put_file(path, file.data(), file.size());
    try {
        auto net = std::make_unique<CheckpointNet>();
        CheckpointOptimizer opt;
        const io::CheckpointExtras extras = io::load_checkpoint(path, *net, opt);
        (void)extras.metadata.dump();  // callers print and walk the metadata
    } catch (const parallax::Error&) {
    }
    try {
        auto net = std::make_unique<CheckpointNet>();
        (void)io::load_checkpoint(path, *net);  // weights only
    } catch (const parallax::Error&) {
    }
    return 0;
}
