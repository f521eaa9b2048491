#include "parallax/core/thread_pool.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

using namespace parallax;

namespace {
// The chunks parallel_for hands out, sorted.
std::vector<std::pair<std::size_t, std::size_t>> chunks_of(ThreadPool& pool, std::size_t n)
{
    std::mutex m;
    std::vector<std::pair<std::size_t, std::size_t>> out;
    pool.parallel_for(n, [&](std::size_t b, std::size_t e) {
        std::lock_guard lock(m);
        out.emplace_back(b, e);
    });
    std::sort(out.begin(), out.end());
    return out;
}
}  // namespace

TEST_CASE("ThreadPool::parallel_for: min(n, size) contiguous chunks c*n/k .. (c+1)*n/k, each once")
{
    ThreadPool pool(3);
    REQUIRE(pool.size() == 3);
    using C = std::vector<std::pair<std::size_t, std::size_t>>;
    CHECK(chunks_of(pool, 10) == C{{0, 3}, {3, 6}, {6, 10}});
    CHECK(chunks_of(pool, 2) == C{{0, 1}, {1, 2}});
    CHECK(chunks_of(pool, 1) == C{{0, 1}});
    CHECK(chunks_of(pool, 0).empty());
    // The same chunks every time: results that depend on them are reproducible.
    for (int i = 0; i < 20; ++i) CHECK(chunks_of(pool, 1000) == C{{0, 333}, {333, 666}, {666, 1000}});
}

TEST_CASE("ThreadPool::parallel_for: every index exactly once, over many jobs")
{
    ThreadPool pool(2);
    for (std::size_t n : {1u, 7u, 64u, 1001u}) {
        std::vector<std::atomic<int>> hits(n);
        for (int job = 0; job < 50; ++job) pool.parallel_for(n, [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) hits[i].fetch_add(1);
        });
        for (std::size_t i = 0; i < n; ++i) CHECK(hits[i].load() == 50);
    }
}

TEST_CASE("ThreadPool: a parallel_for issued inside a chunk runs inline, as one chunk")
{
    ThreadPool pool(2);
    std::atomic<int> inner_calls{0};
    std::atomic<bool> whole{true};
    pool.parallel_for(2, [&](std::size_t, std::size_t) {
        pool.parallel_for(100, [&](std::size_t b, std::size_t e) {
            inner_calls.fetch_add(1);
            if (b != 0 || e != 100) whole = false;
        });
    });
    CHECK(inner_calls.load() == 2);
    CHECK(whole.load());
}

TEST_CASE("ThreadPool: an exception in a chunk reaches the caller, and the pool keeps working")
{
    ThreadPool pool(2);
    CHECK_THROWS_WITH_AS(pool.parallel_for(8, [&](std::size_t b, std::size_t) {
        if (b >= 4) throw std::runtime_error("chunk failed");
    }), "chunk failed", std::runtime_error);
    std::atomic<std::size_t> sum{0};
    pool.parallel_for(100, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) sum.fetch_add(i);
    });
    CHECK(sum.load() == 4950);
}

TEST_CASE("ThreadPool::run_on_all: f(i) once per thread index; const callables too")
{
    ThreadPool pool(2);
    std::mutex m;
    std::multiset<std::size_t> seen;
    const auto f = [&](std::size_t i) {
        std::lock_guard lock(m);
        seen.insert(i);
    };
    pool.run_on_all(f);
    CHECK(seen == std::multiset<std::size_t>{0, 1});
    const auto g = [&](std::size_t b, std::size_t e) { CHECK(b < e); };
    pool.parallel_for(4, g);
}

TEST_CASE("parallel_for(pool, ...): a null pool runs inline as one chunk; n = 0 calls nothing")
{
    std::vector<std::pair<std::size_t, std::size_t>> calls;
    parallel_for(nullptr, 5, [&](std::size_t b, std::size_t e) { calls.emplace_back(b, e); });
    CHECK(calls == std::vector<std::pair<std::size_t, std::size_t>>{{0, 5}});
    calls.clear();
    ThreadPool one(1);
    parallel_for(&one, 0, [&](std::size_t b, std::size_t e) { calls.emplace_back(b, e); });
    CHECK(calls.empty());
    parallel_for(&one, 3, [&](std::size_t b, std::size_t e) { calls.emplace_back(b, e); });
    CHECK(calls == std::vector<std::pair<std::size_t, std::size_t>>{{0, 3}});
}
