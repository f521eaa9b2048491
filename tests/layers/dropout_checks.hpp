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

// A shard of the batch (samples [first, first + n) of it, Context::first_sample = first) draws the
// whole batch's noise for those samples: data-parallel ranks together drop what one process would.
template <class L>
void check_shard_draws_the_batch_noise(float rate, std::size_t batch, std::size_t first, std::size_t n)
{
    using namespace parallax;
    Rng rng(5);
    L l;
    l.rate = rate;
    Tensor<typename L::in_shape, float> x(batch), y, part(n), y_part;
    fill_normal(x, rng, 0.f, 1.f);
    for (std::size_t b = 0; b < n; ++b)
        for (std::size_t i = 0; i < L::in_shape::size; ++i) part.sample(b)[i] = x.sample(first + b)[i];
    typename L::Cache c;
    Context whole{Mode::train, nullptr, Rng(6)}, shard{Mode::train, nullptr, Rng(6)};
    shard.first_sample = first;
    l.forward(x, y, c, whole);
    l.forward(part, y_part, c, shard);
    bool same = true;
    for (std::size_t b = 0; b < n; ++b)
        for (std::size_t i = 0; i < L::in_shape::size; ++i) same = same && y_part.sample(b)[i] == y.sample(first + b)[i];
    CHECK(same);
    Context unshifted{Mode::train, nullptr, Rng(6)};  // without the offset the shard draws samples 0.. instead
    l.forward(part, y_part, c, unshifted);
    bool differs = false;
    for (std::size_t b = 0; b < n; ++b)
        for (std::size_t i = 0; i < L::in_shape::size; ++i) differs = differs || y_part.sample(b)[i] != y.sample(first + b)[i];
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
