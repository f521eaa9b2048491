#include "parallax/core/workspace.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <thread>

using namespace parallax;

namespace {
bool aligned(const void* p) { return reinterpret_cast<std::uintptr_t>(p) % tensor_alignment == 0; }
}  // namespace

TEST_CASE("Workspace: frames nest, takes are aligned and disjoint, and a closed frame's memory is taken again")
{
    Workspace w;
    Workspace::Frame outer(w);
    auto a = outer.take<Shape<3, 5>>(2);  // 30 floats: rounded up to 128 bytes
    CHECK(a.batch() == 2);
    CHECK_FALSE(a.owns());
    CHECK(aligned(a.data()));
    const float* inner_at = nullptr;
    {
        Workspace::Frame inner(w);
        auto b = inner.take<Shape<7>>(1);
        CHECK(aligned(b.data()));
        CHECK(b.data() >= a.data() + a.size());  // past a: disjoint
        inner_at = b.data();
        CHECK(w.high_water_bytes() == 128 + 64);
    }
    auto c = outer.take<Shape<7>>(1);  // where the closed frame's b was
    CHECK(c.data() == inner_at);
    CHECK(w.high_water_bytes() == 128 + 64);
}

TEST_CASE("Workspace: growing keeps what was taken in place, and identical steps stop allocating")
{
    Workspace w;
    auto step = [&] {
        Workspace::Frame f(w);
        auto a = f.take<Shape<100>>(1);
        for (std::size_t i = 0; i < a.size(); ++i) a[i] = float(i);
        auto big = f.take<Shape<100000>>(1);  // does not fit the first chunk: a new one
        big.fill(-1.f);
        bool kept = true;
        for (std::size_t i = 0; i < a.size(); ++i) kept = kept && a[i] == float(i);
        Workspace::Frame g(w);
        auto c = g.take<Shape<1000>>(3);
        c.fill(2.f);
        return kept && big[99999] == -1.f;
    };
    CHECK(step());
    CHECK(w.allocations() == 4);  // the first step grew the stack chunk by chunk (3), then merged them (1)
    CHECK(w.capacity_bytes() == w.high_water_bytes());
    for (int i = 0; i < 5; ++i) CHECK(step());
    CHECK(w.allocations() == 4);  // steady state: none
    CHECK(w.capacity_bytes() == w.high_water_bytes());
    CHECK(w.high_water_bytes() == 448 + 400000 + 12032);  // 100 and 3000 floats rounded up to 64 bytes

    w.trim();
    CHECK(w.capacity_bytes() == 0);
    CHECK(step());
}

TEST_CASE("Workspace: the test programs poison what is taken, so scratch read before it is written shows")
{
    Workspace w;
    {
        Workspace::Frame f(w);
        f.take<Shape<16>>(1).fill(1.f);
    }
    Workspace::Frame f(w);
    auto t = f.take<Shape<16>>(1);  // the same memory, refilled
#ifdef PARALLAX_WORKSPACE_POISON
    CHECK(std::isnan(t[0]));
    CHECK(std::isnan(t[15]));
#else
    CHECK(t[0] == 1.f);  // the memory as the last user left it
#endif
}

TEST_CASE("Workspace: each thread has its own")
{
    Workspace* mine = &Workspace::this_thread();
    Workspace* other = nullptr;
    std::thread([&] { other = &Workspace::this_thread(); }).join();
    CHECK(mine != other);
    CHECK(&Workspace::this_thread() == mine);
}
