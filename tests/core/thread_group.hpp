// tests/core/thread_group.hpp: a data-parallel group of two ranks on two threads of one process, for
// tests of the trainers' distribute() without MPI: core/data_parallel.hpp's collectives over shared
// memory, in rank order (what dist::data_parallel does over MPI; tests/dist runs that path).
//   parallax::test::ThreadGroup g;  std::thread t([&] { b.distribute(g.rank(1)); ... });  a.distribute(g.rank(0));
#pragma once

#include "parallax/core/data_parallel.hpp"

#include <array>
#include <barrier>
#include <cstddef>
#include <cstring>
#include <vector>

namespace parallax::test {

struct ThreadGroup {
    std::barrier<> sync{2};
    std::array<std::vector<unsigned char>, 2> slot;

    void put(int r, const void* d, std::size_t n)
    {
        slot[std::size_t(r)].assign(static_cast<const unsigned char*>(d), static_cast<const unsigned char*>(d) + n);
        sync.arrive_and_wait();
    }
    DataParallel rank(int r)
    {
        DataParallel dp;
        dp.rank = r, dp.size = 2;
        dp.sum = [this, r](float* d, std::size_t n) {
            put(r, d, n * sizeof(float));
            for (std::size_t i = 0; i < n; ++i) {
                float a, b;
                std::memcpy(&a, slot[0].data() + i * sizeof(float), sizeof a);
                std::memcpy(&b, slot[1].data() + i * sizeof(float), sizeof b);
                d[i] = a + b;
            }
            sync.arrive_and_wait();
        };
        dp.broadcast = [this, r](void* d, std::size_t n) {
            put(r, d, n);
            std::memcpy(d, slot[0].data(), n);
            sync.arrive_and_wait();
        };
        dp.all_gather = [this, r](const void* in, void* out, std::size_t n) {
            put(r, in, n);
            std::memcpy(out, slot[0].data(), n);
            std::memcpy(static_cast<unsigned char*>(out) + n, slot[1].data(), n);
            sync.arrive_and_wait();
        };
        return dp;
    }
};

}  // namespace parallax::test
