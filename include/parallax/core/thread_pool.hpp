// parallax/core/thread_pool.hpp: one persistent pool of worker threads, created once, passed around.
//
// `parallel_for(n, f)` cuts [0, n) into at most size() contiguous chunks and calls f(begin, end)
// on each, the calling thread taking the first. Chunks depend only on n and size(), so a kernel
// that writes disjoint outputs gives the same bits for the same thread count. A parallel_for
// issued from inside a worker runs inline (no nested fan-out, no deadlock).
//   parallax::ThreadPool pool(2);
//   pool.parallel_for(rows, [&](std::size_t r0, std::size_t r1) { for (auto r = r0; r < r1; ++r) work(r); });
#pragma once

#include "parallax/config.hpp"

#include <atomic>
#include <algorithm>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <mutex>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

namespace parallax {

// PARALLAX_NUM_THREADS if set, otherwise the hardware's count.
inline std::size_t default_thread_count()
{
    if (const char* env = std::getenv("PARALLAX_NUM_THREADS")) {
        const long v = std::strtol(env, nullptr, 10);
        if (v > 0) return static_cast<std::size_t>(v);
    }
    const unsigned hw = std::thread::hardware_concurrency();
    return hw ? hw : 1;
}

class ThreadPool {
public:
    // `threads` counts the calling thread: ThreadPool(1) starts no worker and runs everything inline.
    explicit ThreadPool(std::size_t threads = default_thread_count())
    {
        PARALLAX_ASSERT(threads >= 1, "parallax::ThreadPool: needs at least one thread");
        for (std::size_t i = 1; i < threads; ++i) workers_.emplace_back([this, i] { worker_loop(i); });
    }
    ~ThreadPool()
    {
        {
            std::lock_guard lock(mutex_);
            stop_ = true;
        }
        wake_.notify_all();
        for (auto& w : workers_) w.join();
    }
    ThreadPool(const ThreadPool&) = delete;
    ThreadPool& operator=(const ThreadPool&) = delete;

    std::size_t size() const noexcept { return workers_.size() + 1; }

    template <class F>
    void parallel_for(std::size_t n, F&& f)
    {
        // f's body is compiled once, into `chunk`, and serves both paths; the pool's machinery (run)
        // is one function for every caller, not one copy per lambda.
        struct Ctx {
            F& f;
            std::size_t n, chunks;
        };
        const auto chunk = [](void* p, std::size_t c) {
            auto& x = *static_cast<Ctx*>(p);
            x.f(c * x.n / x.chunks, (c + 1) * x.n / x.chunks);
        };
        if (n == 0) return;
        Ctx ctx{f, n, std::min(n, size())};
        if (ctx.chunks == 1 || inside_worker()) {
            ctx.chunks = 1;
            chunk(&ctx, 0);
            return;
        }
        run(ctx.chunks, chunk, &ctx);
    }

    // f(thread_index) once on every thread of the pool.
    template <class F>
    void run_on_all(F&& f)
    {
        struct Ctx {
            F& f;
        } ctx{f};
        const auto call = [](void* p, std::size_t i) { static_cast<Ctx*>(p)->f(i); };
        if (size() == 1 || inside_worker()) {
            for (std::size_t i = 0; i < size(); ++i) call(&ctx, i);
            return;
        }
        run(size(), call, &ctx);
    }

private:
    struct Job {
        void (*fn)(void*, std::size_t) = nullptr;
        void* ctx = nullptr;
        std::size_t chunks = 0;
        std::size_t generation = 0;
    };

    static bool& inside_worker() noexcept
    {
        thread_local bool flag = false;
        return flag;
    }

    void run(std::size_t chunks, void (*fn)(void*, std::size_t), void* ctx)
    {
        std::lock_guard caller(submit_);  // one job at a time; callers from several threads queue here
        Job job;
        {
            std::lock_guard lock(mutex_);
            ++generation_;
            job = job_ = {fn, ctx, chunks, generation_};
            pending_.store(chunks - 1, std::memory_order_relaxed);
            error_ = nullptr;
            // Generation in the high half: a worker still holding an older job can never claim a
            // chunk of this one. Chunk 0 is the caller's.
            next_.store((std::uint64_t{generation_} << 32) | 1u, std::memory_order_release);
        }
        wake_.notify_all();
        inside_worker() = true;
        try {
            fn(ctx, 0);
        } catch (...) {
            record_error();
        }
        inside_worker() = false;
        drain(job);  // the caller helps with chunks no worker has picked up yet
        std::unique_lock lock(mutex_);
        done_.wait(lock, [&] { return pending_.load(std::memory_order_acquire) == 0; });
        if (error_) std::rethrow_exception(error_);
    }

    void drain(const Job& job)
    {
        for (;;) {
            std::uint64_t v = next_.load(std::memory_order_acquire);
            std::size_t c;
            do {
                c = static_cast<std::uint32_t>(v);
                if ((v >> 32) != (job.generation & 0xFFFFFFFFu) || c >= job.chunks) return;
            } while (!next_.compare_exchange_weak(v, v + 1, std::memory_order_acq_rel));
            inside_worker() = true;
            try {
                job.fn(job.ctx, c);
            } catch (...) {
                record_error();
            }
            inside_worker() = false;
            if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
                std::lock_guard lock(mutex_);
                done_.notify_all();
            }
        }
    }

    void record_error()
    {
        std::lock_guard lock(mutex_);
        if (!error_) error_ = std::current_exception();
    }

    void worker_loop(std::size_t)
    {
        std::size_t seen = 0;
        Job job;
        for (;;) {
            {
                std::unique_lock lock(mutex_);
                wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
                if (stop_) return;
                seen = generation_;
                job = job_;
            }
            drain(job);
        }
    }

    std::vector<std::thread> workers_;
    std::mutex submit_;
    std::mutex mutex_;
    std::condition_variable wake_, done_;
    Job job_;
    std::atomic<std::uint64_t> next_{0};  // (generation << 32) | next unclaimed chunk
    std::atomic<std::size_t> pending_{0};
    std::size_t generation_ = 0;
    bool stop_ = false;
    std::exception_ptr error_;
};

// Run on `pool` when there is one, inline otherwise: kernels take a nullable pool.
template <class F>
void parallel_for(ThreadPool* pool, std::size_t n, F&& f)
{
    if (pool) pool->parallel_for(n, std::forward<F>(f));
    else if (n) f(std::size_t{0}, n);
}

}  // namespace parallax
