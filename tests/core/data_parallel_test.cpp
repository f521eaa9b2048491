#include "parallax/core/data_parallel.hpp"

#include <doctest/doctest.h>

#include <cstddef>
#include <vector>

using parallax::DataParallel;

namespace {
DataParallel group(int rank, int size, bool collectives = false)
{
    DataParallel dp;
    dp.rank = rank, dp.size = size;
    if (collectives) dp.sum = [](float*, std::size_t) {}, dp.broadcast = [](void*, std::size_t) {};
    return dp;
}
}  // namespace

TEST_CASE("DataParallel: the shares are contiguous, in rank order, cover the batch once and differ by at most one")
{
    for (int size = 1; size <= 5; ++size)
        for (std::size_t n = 0; n <= 13; ++n) {
            // Reference: deal the n items out one at a time, rank 0 first, and count what each rank got.
            std::vector<std::size_t> count(std::size_t(size), 0);
            for (std::size_t i = 0; i < n; ++i) ++count[i % std::size_t(size)];
            std::size_t expect_first = 0;
            for (int r = 0; r < size; ++r) {
                const DataParallel dp = group(r, size);
                const auto [first, last] = dp.share(n);
                CHECK(first == expect_first);
                CHECK(last - first == count[std::size_t(r)]);
                expect_first += count[std::size_t(r)];
            }
            CHECK(expect_first == n);
        }
}

TEST_CASE("DataParallel: one process by default; a group of several needs both collectives and a rank inside it")
{
    const DataParallel alone;
    CHECK(!alone.distributed());
    CHECK(alone.root());
    CHECK_NOTHROW(alone.validate());
    CHECK(alone.share(7).first == 0);
    CHECK(alone.share(7).second == 7);
    CHECK_THROWS_AS(group(0, 2).validate(), parallax::Error);  // no collectives
    CHECK_THROWS_AS(group(2, 2, true).validate(), parallax::Error);
    CHECK_THROWS_AS(group(0, 0, true).validate(), parallax::Error);
    CHECK_NOTHROW(group(1, 2, true).validate());
}
