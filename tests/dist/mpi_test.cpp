// dist/mpi.hpp under `mpirun -np 2` (ctest and meson test start it so; one rank works too). Every rank runs
// every case in the same order, so the collectives meet; only CHECKs (never REQUIREs), since a rank that
// left a case early would leave the other waiting in a collective. The expected values are computed
// here from each rank's inputs, which every rank can rebuild, not by the code under test.
// `mpi_test --abort-demo` is the failing-rank program of tests/dist/abort_test.sh: rank 1 throws inside
// run_ranks while rank 0 waits in a barrier, and the job must end with rank 1's message.
#include "parallax/dist/mpi.hpp"

#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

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

TEST_CASE("all_reduce_sum: the rank-ordered sum, bit for bit on every rank, across the 1 Mi-element pieces")
{
    Communicator world;
    const std::size_t n = (std::size_t(1) << 20) + 3;  // two pieces, the second of 3 elements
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
