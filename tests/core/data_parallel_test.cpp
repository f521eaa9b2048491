#include "parallax/core/data_parallel.hpp"

#include <doctest/doctest.h>

#include <cstddef>
#include <cstring>
#include <vector>

using parallax::DataParallel;

namespace {
DataParallel group(int rank, int size, bool collectives = false)
{
    DataParallel dp;
    dp.rank = rank, dp.size = size;
    if (collectives) {
        dp.sum = [](float*, std::size_t) {};
        dp.broadcast = [](void*, std::size_t) {};
        dp.all_gather = [](const void*, void*, std::size_t) {};
    }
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

TEST_CASE("DataParallel: gather is a copy in one process and all_gather of the bytes in a group")
{
    const DataParallel alone;
    const int mine[3] = {4, 5, 6};
    int all[6] = {};
    alone.gather(mine, 3, all);
    CHECK(all[0] == 4);
    CHECK(all[2] == 6);
    CHECK(all[3] == 0);
    DataParallel two = group(0, 2, true);
    std::size_t bytes = 0;
    two.all_gather = [&](const void* in, void* out, std::size_t n) {  // stands in for rank 1 sending 7, 8, 9
        bytes = n;
        std::memcpy(out, in, n);
        const int other[3] = {7, 8, 9};
        std::memcpy(static_cast<char*>(out) + n, other, n);
    };
    two.gather(mine, 3, all);
    CHECK(bytes == 3 * sizeof(int));
    CHECK(all[2] == 6);
    CHECK(all[3] == 7);
    CHECK(all[5] == 9);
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
    DataParallel two = group(1, 2, true);
    two.all_gather = {};
    CHECK_THROWS_AS(two.validate(), parallax::Error);  // each of the three is needed
}
