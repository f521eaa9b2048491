// dist/mpi.hpp under `mpirun -np 2` (ctest and meson test start it so; one rank works too). Every rank runs
// every case in the same order, so the collectives meet; only CHECKs (never REQUIREs), since a rank that
// left a case early would leave the other waiting in a collective. The expected values are computed
// here from each rank's inputs, which every rank can rebuild, not by the code under test.
// `mpi_test --abort-demo` is the failing-rank program of tests/dist/abort_test.sh: rank 1 throws inside
// run_ranks while rank 0 waits in a barrier, and the job must end with rank 1's message.
#include "parallax/dist/mpi.hpp"
#include "parallax/vision/view_synthesis_trainer.hpp"

#include "../vision/tiny_vs_net.hpp"

#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

using parallax::dist::Communicator;

namespace {
// Rank r's input: values whose sum depends on the order of the additions once there are 3+ ranks.
float input(int rank, std::size_t i)
{
    return float(std::sin(0.001 * double(i) + rank)) * (rank % 2 ? 1e-3f : 1e4f) + float(i % 7) * 0.1f;
}
}  // namespace

TEST_CASE("rank and size: every rank its own rank, gathered in rank order on rank 0")
{
    Communicator world;
    CHECK(world.size() >= 1);
    CHECK(world.rank() >= 0);
    CHECK(world.rank() < world.size());
    const auto all = world.gather("rank " + std::to_string(world.rank()));
    if (world.root()) {
        REQUIRE(all.size() == std::size_t(world.size()));
        for (int r = 0; r < world.size(); ++r) CHECK(all[std::size_t(r)] == "rank " + std::to_string(r));
    } else {
        CHECK(all.empty());
    }
}

TEST_CASE("gather: strings of different lengths, the empty one included, on a rank other than 0")
{
    Communicator world;
    const int to = world.size() - 1;
    const std::string mine = world.rank() == 0 ? std::string() : std::string(std::size_t(world.rank()) * 1000, char('a' + world.rank()));
    const auto all = world.gather(mine, to);
    if (world.rank() == to) {
        CHECK(all.size() == std::size_t(world.size()));
        for (int r = 0; r < world.size(); ++r)
            CHECK(all[std::size_t(r)] == (r == 0 ? std::string() : std::string(std::size_t(r) * 1000, char('a' + r))));
    } else {
        CHECK(all.empty());
    }
}

TEST_CASE("broadcast: buffers, vectors that the receivers resize, strings")
{
    Communicator world;
    std::vector<double> buf(1000, -1.0);
    if (world.root())
        for (std::size_t i = 0; i < buf.size(); ++i) buf[i] = 0.5 * double(i);
    world.broadcast(buf.data(), buf.size());
    bool same = true;
    for (std::size_t i = 0; i < buf.size(); ++i) same = same && buf[i] == 0.5 * double(i);
    CHECK(same);

    std::vector<std::uint64_t> v;
    if (world.root()) v = {1, 2, 3, 1ull << 40};
    world.broadcast(v);
    CHECK(v == std::vector<std::uint64_t>{1, 2, 3, 1ull << 40});

    std::string s = world.root() ? R"({"setup": "view_synthesis", "seed": 3})" : "stale";
    world.broadcast(s);
    CHECK(s == R"({"setup": "view_synthesis", "seed": 3})");
}

TEST_CASE("all_reduce_sum: the rank-ordered sum, bit for bit on every rank, across pieces and padded chunks")
{
    Communicator world;
    // Pieces are 1 Mi elements per rank: two pieces, the second of 3 elements (chunks padded when size > 1).
    const std::size_t n = (std::size_t(world.size()) << 20) + 3;
    std::vector<float> x(n);
    for (std::size_t i = 0; i < n; ++i) x[i] = input(world.rank(), i);
    world.all_reduce_sum(x.data(), x.size());
    std::size_t wrong = 0;
    for (std::size_t i = 0; i < n; ++i) {
        float expect = input(0, i);
        for (int r = 1; r < world.size(); ++r) expect += input(r, i);
        if (std::memcmp(&expect, &x[i], sizeof(float)) != 0) ++wrong;
    }
    CHECK(wrong == 0);
    // Every rank holds the same bits: rank 0's copy, broadcast, equals each rank's own.
    std::vector<float> from_root = x;
    world.broadcast(from_root.data(), from_root.size());
    CHECK(std::memcmp(from_root.data(), x.data(), n * sizeof(float)) == 0);
}

TEST_CASE("all_reduce_mean and the native MPI_Allreduce agree with the ordered sum to rounding")
{
    Communicator world;
    const std::size_t n = 4097;
    std::vector<double> mean(n), native(n);
    for (std::size_t i = 0; i < n; ++i) mean[i] = native[i] = double(input(world.rank(), i));
    world.all_reduce_mean(mean.data(), n);
    world.all_reduce_mean(native.data(), n, /*native=*/true);
    double worst = 0;
    for (std::size_t i = 0; i < n; ++i) {
        double expect = 0;
        for (int r = 0; r < world.size(); ++r) expect += double(input(r, i));
        expect /= world.size();
        worst = std::max({worst, std::abs(mean[i] - expect), std::abs(native[i] - expect)});
    }
    CHECK(worst <= 1e-9);
    CHECK(world.all_reduce_sum(double(world.rank() + 1)) == doctest::Approx(world.size() * (world.size() + 1) / 2.0));
}

TEST_CASE("an MPI error is a parallax::dist::Error with MPI's own message, and the job goes on")
{
    Communicator world;
    float x = 1;
    // A root outside the communicator: MPI_ERR_ROOT, returned (not aborted) and thrown.
    CHECK_THROWS_AS(world.broadcast(&x, 1, world.size() + 5), parallax::dist::Error);
    try {
        world.broadcast(&x, 1, world.size() + 5);
    } catch (const parallax::Error& e) {
        const std::string what = e.what();
        CHECK(what.find("[parallax.mpi] MPI_Bcast: ") == 0);
        CHECK(what.size() > std::strlen("[parallax.mpi] MPI_Bcast: "));
    }
    world.barrier();  // the communicator still works
    CHECK(world.all_reduce_sum(1.0) == double(world.size()));
}

namespace {
namespace vs = parallax::vision;
using parallax::Rng;
constexpr std::size_t side = 8;
using Pairs = parallax::test::MemoryPairs<side>;

vs::ViewSynthesisTrainOptions dp_options() { return parallax::test::small_vs_options(6); }  // shares of 3 + 3 on 2 ranks, 2 + 2 + 2 on 3

template <class Net>
std::vector<float> state_of(Net& net)
{
    std::vector<float> out;
    net.visit_parameters([&](std::string_view, auto& p) { out.insert(out.end(), p.value.begin(), p.value.end()); });
    net.visit_buffers([&](std::string_view, auto& t) { out.insert(out.end(), t.begin(), t.end()); });
    return out;
}

// `steps` steps from the same seed, distributed over `world` or (world == nullptr) in this process alone.
template <class Net>
std::vector<float> train(const Communicator* world, std::size_t steps, std::vector<double>* losses = nullptr)
{
    const Pairs data(12);
    Net net;
    Rng init(3);
    net.init(init);
    vs::ViewSynthesisTrainer trainer(net, dp_options(), data.size(), 11);
    if (world) trainer.distribute(parallax::dist::data_parallel(*world));
    while (trainer.step() < steps) {
        const auto s = trainer.train_step(data);
        if (losses) losses->push_back(s.loss);
    }
    return state_of(net);
}

// Every rank holds rank 0's bits.
bool same_on_every_rank(const Communicator& world, const std::vector<float>& x)
{
    std::vector<float> root = x;
    world.broadcast(root);
    const int same = root.size() == x.size() && std::memcmp(root.data(), x.data(), x.size() * sizeof(float)) == 0;
    return world.all_reduce_sum(double(same)) == double(world.size());
}
}  // namespace

TEST_CASE("data parallel view synthesis: the ranks' shares make the one-process step, to the order of the additions")
{
    // A net whose samples meet only in the loss (no BatchNorm), flips and jitter on: each rank augments
    // its share with the pairs' global positions, so the batch is the one-process batch and only the
    // order in which the per-pair gradients are added differs (the ranks' sums, then their sum).
    using Net = parallax::test::TinyVsNet<side, side, float, false>;
    Communicator world;
    std::vector<double> one_loss, dp_loss;
    const auto one = train<Net>(nullptr, 8, &one_loss);
    const auto dp = train<Net>(&world, 8, &dp_loss);
    CHECK(same_on_every_rank(world, dp));
    REQUIRE(one.size() == dp.size());
    REQUIRE(one_loss.size() == dp_loss.size());
    double worst_loss = 0, worst = 0, moved = 0;
    for (std::size_t i = 0; i < one_loss.size(); ++i) worst_loss = std::max(worst_loss, std::abs(one_loss[i] - dp_loss[i]) / one_loss[i]);
    const auto start = [] {
        Net net;
        Rng init(3);
        net.init(init);
        return state_of(net);
    }();
    for (std::size_t i = 0; i < one.size(); ++i) worst = std::max(worst, double(std::abs(one[i] - dp[i]))), moved = std::max(moved, double(std::abs(one[i] - start[i])));
    CHECK(worst_loss <= 1e-6);  // float rounding of the loss's sum (the reported loss is summed as float)
    CHECK(worst <= 1e-6);       // 8 AdamW steps of lr <= 1e-2 from gradients that differ in their last bits
    CHECK(moved >= 1e-2);       // and the parameters did move: the comparison is not of two untouched nets
}

TEST_CASE("data parallel view synthesis: BatchNorm's running statistics are rank 0's on every rank, and a resumed run is exact")
{
    using Net = parallax::test::TinyVsNet<side, side>;
    Communicator world;
    const auto whole = train<Net>(&world, 7);
    CHECK(same_on_every_rank(world, whole));

    // Stopped after 3 steps (rank 0 writes the checkpoint), then fresh nets on every rank load it and go on.
    std::string dir = world.root() ? (std::filesystem::temp_directory_path() / ("parallax_dp_" + std::to_string(::getpid()))).string() : "";
    world.broadcast(dir);
    const std::filesystem::path ckpt = std::filesystem::path(dir) / "checkpoint.bin";
    if (world.root()) std::filesystem::create_directories(dir);
    const Pairs data(12);
    {
        Net net;
        Rng init(3);
        net.init(init);
        vs::ViewSynthesisTrainer trainer(net, dp_options(), data.size(), 11);
        trainer.distribute(parallax::dist::data_parallel(world));
        while (trainer.step() < 3) trainer.train_step(data);
        trainer.save(ckpt);
    }
    world.barrier();
    Net net;  // another initialisation: everything must come from the checkpoint
    Rng init(99);
    net.init(init);
    vs::ViewSynthesisTrainer trainer(net, dp_options(), data.size(), 11);
    trainer.distribute(parallax::dist::data_parallel(world));
    trainer.load(ckpt);
    CHECK(trainer.step() == 3);
    while (trainer.step() < 7) trainer.train_step(data);
    const auto resumed = state_of(net);
    CHECK(resumed.size() == whole.size());
    CHECK(std::memcmp(resumed.data(), whole.data(), whole.size() * sizeof(float)) == 0);
    world.barrier();
    if (world.root()) std::filesystem::remove_all(dir);
}

int main(int argc, char** argv)
{
    parallax::dist::Environment env(argc, argv);
    Communicator world;
    for (int i = 1; i < argc; ++i)
        if (std::strcmp(argv[i], "--abort-demo") == 0)
            return parallax::dist::run_ranks(world, [&] {
                if (world.rank() == 1) throw std::runtime_error("rank 1 failed on purpose (tests/dist/abort_test.sh)");
                world.barrier();  // rank 0 waits here for a rank that will never come
            });
    doctest::Context ctx(argc, argv);
    if (!world.root()) ctx.setOption("minimal", true);  // one summary (rank 0's); other ranks print only their failures
    return ctx.run();
}
