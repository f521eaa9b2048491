// The checks Dropout and DropPath share, written once: their noise is a function of the context's
// seed and call count only (never of the thread count), and they store nothing.
#pragma once

#include "parallax/core/context.hpp"
#include "parallax/core/random.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/io/serialize.hpp"

#include <doctest/doctest.h>

#include <cstddef>
#include <sstream>

namespace dropout_checks {

// Serial and pooled train forwards of one seed agree bit for bit; the next call draws new noise.
template <class L>
void check_noise_is_seeded(float rate, std::size_t batch)
{
    using namespace parallax;
    Rng rng(2);
    L l;
    l.rate = rate;
    Tensor<typename L::in_shape, float> x(batch), y1, y2, y3;
    fill_normal(x, rng, 0.f, 1.f);
    typename L::Cache c;
    ThreadPool pool(2);
    Context serial{Mode::train, nullptr, Rng(3)}, parallel{Mode::train, &pool, Rng(3)};
    l.forward(x, y1, c, serial);
    l.forward(x, y2, c, parallel);
    bool same = true;
    for (std::size_t i = 0; i < y1.size(); ++i) same = same && y1[i] == y2[i];
    CHECK(same);
    l.forward(x, y3, c, serial);  // the next call draws new noise
    bool differs = false;
    for (std::size_t i = 0; i < y1.size(); ++i) differs = differs || y1[i] != y3[i];
    CHECK(differs);
}

// A save/load round trip writes no tensor and leaves the (run-time) rate alone.
template <class L>
void check_nothing_to_store()
{
    L a, b;
    std::stringstream s;
    parallax::io::save_state(a, s);
    CHECK(parallax::io::collect_state(a).empty());
    parallax::io::load_state(b, s, "memory");
    CHECK(b.rate == a.rate);
}

}  // namespace dropout_checks
