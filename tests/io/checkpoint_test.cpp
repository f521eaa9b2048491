#include "parallax/io/checkpoint.hpp"

#include "parallax/core/random.hpp"
#include "parallax/layers/linear.hpp"
#include "parallax/nets/sequential.hpp"

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <span>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace parallax;

namespace {
using Net = SequentialLayer<Shape<4>, float, Linear<3>, Linear<2>>;
using Shorter = SequentialLayer<Shape<4>, float, Linear<3>>;
using Wider = SequentialLayer<Shape<4>, float, Linear<5>, Linear<2>>;

// The optimizer interface of optim/ (visit_state with float moments and a uint64 counter).
struct MockAdam {
    std::vector<float> exp_avg, exp_avg_sq;
    std::uint64_t step = 0;
    explicit MockAdam(std::size_t n) : exp_avg(n), exp_avg_sq(n) {}
    template <class F>
    void visit_state(F&& f)
    {
        f("exp_avg", std::span<float>(exp_avg));
        f("exp_avg_sq", std::span<float>(exp_avg_sq));
        f("step", std::span<std::uint64_t>(&step, 1));
    }
};

struct TempDir {
    fs::path path;
    TempDir() : path(fs::temp_directory_path() / ("parallax_checkpoint_test_" + std::to_string(::getpid()))) { fs::create_directories(path); }
    ~TempDir() { fs::remove_all(path); }
};

std::vector<float> weights_of(Net& net)
{
    std::vector<float> w;
    net.visit_parameters([&](std::string_view, auto& p) { w.insert(w.end(), p.value.begin(), p.value.end()); });
    return w;
}

struct Saved {
    Net net;
    MockAdam opt{parameter_count(net)};
    io::CheckpointExtras extras;
    Rng rng{7};
};

void fill(Saved& s, const fs::path& p)
{
    Rng init(1);
    s.net.init(init);
    for (std::size_t i = 0; i < s.opt.exp_avg.size(); ++i) {
        s.opt.exp_avg[i] = 0.5f * static_cast<float>(i);
        s.opt.exp_avg_sq[i] = 1.0f / static_cast<float>(i + 1);
    }
    s.opt.step = 12345;
    s.extras.metadata = {{"step", 12345}, {"config", {{"lr", 3e-4}}}};
    (void)s.rng.next_u64();
    s.extras.put("rng", s.rng.state());
    s.extras.put("episodes", std::uint64_t{99});
    io::save_checkpoint(p, s.net, s.opt, s.extras);
}

std::string load_error(const fs::path& p, std::string* what = nullptr)
{
    Net net;
    MockAdam opt(parameter_count(net));
    try {
        io::load_checkpoint(p, net, opt);
    } catch (const io::Error& e) {
        if (what) *what = e.what();
        return e.id();
    }
    return "none";
}

std::vector<char> bytes_of(const fs::path& p) { return io::read_file(p); }
// Damaged copies are written plainly: hundreds of atomic (fsynced) writes would only slow the test.
void put(const fs::path& p, const std::vector<char>& b)
{
    fs::remove(p);  // a fresh inode: ext4 flushes files that are truncated and rewritten (auto_da_alloc)
    std::ofstream(p, std::ios::binary).write(b.data(), static_cast<std::streamsize>(b.size()));
}
// Rewrites the trailing checksum, to build files that are damaged *and* self-consistent.
void reseal(std::vector<char>& b)
{
    const std::uint64_t h = io::detail::fnv1a64(b.data(), b.size() - 8);
    std::memcpy(b.data() + b.size() - 8, &h, 8);
}
}  // namespace

TEST_CASE("checkpoint: round trip of weights, optimizer state, metadata and blobs")
{
    TempDir dir;
    const fs::path p = dir.path / "ckpt.bin";
    Saved s;
    fill(s, p);

    Net net;
    MockAdam opt(parameter_count(net));
    const auto extras = io::load_checkpoint(p, net, opt);
    CHECK(weights_of(net) == weights_of(s.net));
    CHECK(opt.exp_avg == s.opt.exp_avg);
    CHECK(opt.exp_avg_sq == s.opt.exp_avg_sq);
    CHECK(opt.step == 12345);
    CHECK(extras.metadata == s.extras.metadata);
    CHECK(extras.get<std::uint64_t>("episodes") == 99);
    Rng restored;
    restored.set_state(extras.get<Rng::State>("rng"));
    CHECK(restored.next_u64() == s.rng.next_u64());  // the stream continues where it was saved
    CHECK_THROWS_WITH_AS(extras.get<std::uint32_t>("episodes"), doctest::Contains("blob 'episodes' has 8 bytes"), io::Error);
    CHECK_THROWS_WITH_AS(extras.get<std::uint64_t>("nope"), doctest::Contains("no blob named 'nope'"), io::Error);

    // Weights alone: into a model without an optimizer, and saved without one.
    Net only;
    io::load_checkpoint(p, only);
    CHECK(weights_of(only) == weights_of(s.net));
    io::save_checkpoint(dir.path / "weights.bin", s.net);
    Net again;
    CHECK(io::load_checkpoint(dir.path / "weights.bin", again).metadata == io::Json::object());
    CHECK(weights_of(again) == weights_of(s.net));
    // ...but an optimizer that expects state finds none.
    CHECK(load_error(dir.path / "weights.bin") == "missing");
}

TEST_CASE("checkpoint: every kind of damage is caught and leaves the model untouched")
{
    TempDir dir;
    const fs::path p = dir.path / "ckpt.bin";
    Saved s;
    fill(s, p);
    const auto good = bytes_of(p);
    const fs::path bad = dir.path / "bad.bin";

    CHECK(load_error(dir.path / "missing.bin") == "open");

    // Truncation at several points, including inside the header and just before the checksum.
    for (std::size_t cut : {std::size_t{0}, std::size_t{3}, std::size_t{8}, std::size_t{12}, std::size_t{20}, std::size_t{30},
                            good.size() / 2, good.size() - 8, good.size() - 1}) {
        put(bad, std::vector<char>(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(cut)));
        INFO("cut at " << cut);
        CHECK(load_error(bad) == "truncated");
    }
    // Trailing garbage.
    auto longer = good;
    longer.push_back('x');
    put(bad, longer);
    CHECK(load_error(bad) == "format");

    // A flipped bit anywhere is an error; past the header it is always the checksum.
    for (std::size_t i = 0; i < good.size(); ++i) {
        auto d = good;
        d[i] = static_cast<char>(d[i] ^ 0x04);
        put(bad, d);
        const std::string id = load_error(bad);
        INFO("flipped byte " << i);
        if (i < 8) CHECK(id == "format");
        else if (i < 12) CHECK(id == "version");
        else if (i >= 16 && i < 24) CHECK((id == "truncated" || id == "format"));
        else CHECK(id == "checksum");
    }

    // Another format version, otherwise intact.
    auto v2 = good;
    v2[8] = 2;
    reseal(v2);
    put(bad, v2);
    std::string what;
    CHECK(load_error(bad, &what) == "version");
    CHECK(what.find("version 2, this build reads version 1") != std::string::npos);

    // A self-consistent file whose record count is absurd: parsed defensively, not trusted.
    auto absurd = good;
    std::uint64_t meta_len;
    std::memcpy(&meta_len, absurd.data() + 24, 8);
    const std::size_t count_at = 24 + 8 + static_cast<std::size_t>(meta_len);
    const std::uint64_t huge = 1u << 30;
    std::memcpy(absurd.data() + count_at, &huge, 8);
    reseal(absurd);
    put(bad, absurd);
    CHECK(load_error(bad) == "format");

    // A failed load (shape error on the second layer) does not change the first one.
    Wider wider;
    Rng init(5);
    wider.init(init);
    std::vector<float> before;
    wider.visit_parameters([&](std::string_view, auto& q) { before.insert(before.end(), q.value.begin(), q.value.end()); });
    CHECK_THROWS_WITH_AS(io::load_checkpoint(p, wider), doctest::Contains("model tensor '0.weight' is float32 (3, 4) in the file, float32 (5, 4) here"), io::Error);
    std::vector<float> after;
    wider.visit_parameters([&](std::string_view, auto& q) { after.insert(after.end(), q.value.begin(), q.value.end()); });
    CHECK(after == before);
}

TEST_CASE("checkpoint: names and shapes of model and optimizer must match")
{
    TempDir dir;
    const fs::path p = dir.path / "ckpt.bin";
    Saved s;
    fill(s, p);

    Shorter shorter;  // the file has 1.weight, 1.bias that this model lacks
    try {
        io::load_checkpoint(p, shorter);
        FAIL("a smaller model must not load silently");
    } catch (const io::Error& e) {
        CHECK(e.id() == "unexpected");
        CHECK(std::string(e.what()).find("model tensor '1.weight'") != std::string::npos);
    }
    io::save_checkpoint(dir.path / "short.bin", shorter);
    Net net;
    CHECK_THROWS_WITH_AS(io::load_checkpoint(dir.path / "short.bin", net), doctest::Contains("[parallax.io.missing]"), io::Error);

    MockAdam small(3);
    CHECK_THROWS_WITH_AS(io::load_checkpoint(p, net, small), doctest::Contains("optimizer tensor 'exp_avg' is float32 (23) in the file, float32 (3) here"), io::Error);
    SequentialLayer<Shape<4>, double, Linear<3>, Linear<2>> dnet;
    CHECK_THROWS_WITH_AS(io::load_checkpoint(p, dnet), doctest::Contains("is float32 (3, 4) in the file, float64 (3, 4) here"), io::Error);
}

// Regression (issue 18): metadata nested deeper than any writer makes is refused at load, so code
// that walks or dump()s the metadata cannot recurse as deep as the file chooses.
TEST_CASE("checkpoint: metadata nested past the JSON depth bound is a 'format' error")
{
    TempDir dir;
    const fs::path p = dir.path / "deep.bin";
    Saved s;
    fill(s, p);
    io::Json deep = io::Json::array();
    for (int i = 0; i < 200; ++i) deep = io::Json::array({deep});  // 201 levels (the bound is 64)
    s.extras.metadata = {{"config", deep}};
    io::save_checkpoint(p, s.net, s.opt, s.extras);
    std::string what;
    CHECK(load_error(p, &what) == "format");
    CHECK(what.find("deep.bin: JSON nested more than 64 levels deep") != std::string::npos);
    s.extras.metadata = {{"config", io::Json::array({io::Json::array({1})})}};  // shallow nesting still loads
    io::save_checkpoint(p, s.net, s.opt, s.extras);
    CHECK(load_error(p) == "none");
}
