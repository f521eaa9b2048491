// parallax/core/data_parallel.hpp: the process group of a data-parallel trainer, as the trainers see it.
//
// MPI-free on purpose: dist::data_parallel(communicator) (parallax/dist/mpi.hpp) fills the three
// collectives from MPI, and everything that trains takes a DataParallel without knowing what moves the
// bytes. The default is one process, for which the trainers run exactly as they do without one.
// A global batch of n items is cut into `size` contiguous shares (the first n % size ranks one item
// more); each rank computes on its share with the items' global positions (augmentation and dropout
// noise are drawn per global item, Context::first_sample), scales its gradient by share / n and the
// sums meet in one all-reduce, so the step is the one-process step up to the order of the additions.
//   parallax::DataParallel dp = parallax::dist::data_parallel(world);
//   const auto [first, last] = dp.share(batch);
#pragma once

#include "parallax/config.hpp"

#include <algorithm>
#include <cstddef>
#include <functional>
#include <type_traits>
#include <utility>

namespace parallax {

struct DataParallel {
    int rank = 0, size = 1;
    // In place: every rank's buffer replaced by the sum over the group, the same bits on every rank.
    std::function<void(float*, std::size_t)> sum;
    // In place: rank 0's bytes on every rank.
    std::function<void(void*, std::size_t)> broadcast;
    // all_gather(mine, all, bytes): every rank's `bytes` bytes, in rank order, into all (size x bytes).
    std::function<void(const void*, void*, std::size_t)> all_gather;

    bool distributed() const noexcept { return size > 1; }
    bool root() const noexcept { return rank == 0; }

    // This rank's items [first, last) of a global batch of n: contiguous, in rank order.
    std::pair<std::size_t, std::size_t> share(std::size_t n) const noexcept
    {
        const std::size_t r = std::size_t(rank), s = std::size_t(size), base = n / s, extra = n % s;
        const std::size_t first = r * base + std::min(r, extra);
        return {first, first + base + (r < extra ? 1 : 0)};
    }

    // all_gather of trivially copyable elements: `n` of this rank's into `all` (size x n, rank order);
    // one process: a copy.
    template <class T>
    void gather(const T* mine, std::size_t n, T* all) const
    {
        static_assert(std::is_trivially_copyable_v<T>, "parallax::DataParallel::gather: trivially copyable elements");
        if (!distributed()) std::copy_n(mine, n, all);
        else if (n) all_gather(mine, all, n * sizeof(T));
    }

    // The group is usable: a rank inside it, and the collectives set when there is more than one process.
    void validate() const
    {
        PARALLAX_ASSERT(size >= 1 && rank >= 0 && rank < size, "parallax::DataParallel: rank must lie in [0, size)");
        PARALLAX_ASSERT(size == 1 || (sum && broadcast && all_gather),
                        "parallax::DataParallel: a group of several processes needs sum, broadcast and all_gather");
    }
};

}  // namespace parallax
