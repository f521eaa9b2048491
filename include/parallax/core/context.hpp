// parallax/core/context.hpp: what a forward or backward call needs besides tensors and weights.
//
// The mode (train: batch statistics, dropout and drop-path on; eval: running statistics, identity),
// the thread pool the kernels may use (null: run inline) and the random stream of stochastic
// layers. Each stochastic layer call takes `ctx.next_rng()`, a fresh split in call order, then
// splits that per sample, so the noise depends on the seed and the step, never on thread count (or
// on how a data-parallel batch is shared out: first_sample).
//   parallax::Context ctx{parallax::Mode::train, &pool, parallax::Rng(seed)};
//   net.forward(x, y, cache, ctx);
#pragma once

#include "parallax/core/random.hpp"
#include "parallax/core/thread_pool.hpp"

#include <cstdint>

namespace parallax {

enum class Mode { train, eval };

struct Context {
    Mode mode = Mode::eval;
    ThreadPool* pool = nullptr;
    Rng rng{0};
    std::uint64_t calls = 0;       // stochastic layer calls so far; the next one gets rng.split(calls)
    bool check_finite = false;     // layers that support it assert their outputs are finite (NaN hunting)
    // Global position of the batch's sample 0: per-sample noise is drawn for sample first_sample + b, so a
    // data-parallel shard (core/data_parallel.hpp) draws what the whole batch in one process would.
    std::uint64_t first_sample = 0;

    bool training() const noexcept { return mode == Mode::train; }
    Rng next_rng() noexcept { return rng.split(calls++); }
};

}  // namespace parallax
