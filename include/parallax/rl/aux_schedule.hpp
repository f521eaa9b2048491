// parallax/rl/aux_schedule.hpp: when the auxiliary trainer runs beside PPO: inline (the reference) or on its own thread (SPEC Decisions 19, 21).
//
// sync: every frame goes straight into the AuxTrainer, which updates the policy's extractor every
// `every` frames, so features change within a rollout. async (the thesis's "trained in parallel"):
// the trainer updates a shadow copy of the extractor on its own thread and thread pool while the
// rollout and the PPO update run; the policy's extractor receives the shadow's weights only in
// finish(), at the end of every update. Both schedules make the same trainer calls on the same
// frames in the same order, so the trainer's numbers depend on the frames alone, never on timing:
// one seed and thread count give one result. The price is staleness: during rollout k the policy
// encodes with the weights reached at the end of rollout k - 1 (up to n_steps * n_envs / every
// updates old at the rollout's end; sync is at most one update old).
//   parallax::rl::AuxSchedule<Fx> aux(fx, cfg, total_updates, seed, /*async=*/true, 1, &pool);
//   aux.begin(frames); for (...) aux.add(left, right, depth);  ...PPO...;  aux.finish();
#pragma once

#include "parallax/config.hpp"
#include "parallax/core/thread_pool.hpp"
#include "parallax/rl/aux_trainer.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

namespace parallax::rl {

// dst's parameters and buffers (BatchNorm statistics) := src's; the two are the same type.
template <class Extractor>
void copy_weights(Extractor& src, Extractor& dst)
{
    std::vector<float*> to;
    dst.visit_parameters([&](auto, auto& p) { to.push_back(p.value.data()); });
    dst.visit_buffers([&](auto, auto& t) { to.push_back(t.data()); });
    std::size_t k = 0;
    src.visit_parameters([&](auto, auto& p) { std::copy_n(p.value.data(), p.value.size(), to[k++]); });
    src.visit_buffers([&](auto, auto& t) { std::copy_n(t.data(), t.size(), to[k++]); });
}

template <class Extractor>
class AuxSchedule {
public:
    using image_shape = typename Extractor::image_shape;
    static constexpr std::size_t pixels = image_shape::dim(0) * image_shape::dim(1);

    // async: `threads` is the trainer's own pool (the caller's pool keeps its threads for the rollout).
    AuxSchedule(Extractor& policy_fx, const AuxTrainerConfig& cfg, std::uint64_t total_updates, std::uint64_t seed, bool async,
                std::size_t threads, ThreadPool* pool)
        : policy_(policy_fx), async_(async)
    {
        if (async_) {
            PARALLAX_ASSERT(threads >= 1, "parallax::rl::AuxSchedule: the asynchronous trainer needs at least one thread");
            pool_ = std::make_unique<ThreadPool>(threads);
            shadow_ = std::make_unique<Extractor>();
            copy_weights(policy_, *shadow_);
            trainer_.emplace(*shadow_, cfg, total_updates, seed, pool_.get());
        } else {
            trainer_.emplace(policy_, cfg, total_updates, seed, pool);
        }
    }
    AuxSchedule(const AuxSchedule&) = delete;
    AuxSchedule& operator=(const AuxSchedule&) = delete;
    ~AuxSchedule()
    {
        if (!worker_.joinable()) return;
        cancel_.store(true);  // the caller failed mid-rollout: stop waiting for frames that will not come
        published_.store(expected_ + 1, std::memory_order_release);
        published_.notify_one();
        worker_.join();
    }

    bool async() const noexcept { return async_; }

    // Data parallel (AuxTrainer::distribute). Async: the trainer's thread calls dp's collectives while
    // the caller's thread may call its own, so dp must be a group of its own (dist: a duplicated
    // communicator, and MPI initialised with MPI_THREAD_MULTIPLE).
    void distribute(DataParallel dp)
    {
        PARALLAX_ASSERT(!worker_.joinable(), "parallax::rl::AuxSchedule::distribute: call it between rollouts");
        trainer_->distribute(std::move(dp));
    }

    // Announces the `frames` frames that will arrive before finish() (async: starts the worker).
    void begin(std::size_t frames)
    {
        if (!async_) return;
        finish();  // a rollout without an update in between: the previous frames are trained first
        const std::size_t rgb = pixels * 3;
        if (left_.size() < frames * rgb) {
            left_.resize(frames * rgb);
            right_.resize(frames * rgb);
            depth_.resize(frames * pixels);
        }
        has_right_.assign(frames, 0);
        expected_ = frames;
        published_.store(0, std::memory_order_relaxed);
        error_ = nullptr;
        worker_ = std::thread([this] { work(); });
    }

    // One frame (left, right RGB8 (H, W, 3), right may be null; left depth (H, W) in metres).
    void add(const std::uint8_t* left, const std::uint8_t* right, const float* depth)
    {
        if (!async_) {
            const auto t0 = std::chrono::steady_clock::now();
            trainer_->add(left, right, depth);
            trainer_->step();
            busy_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            return;
        }
        const std::size_t i = published_.load(std::memory_order_relaxed);
        PARALLAX_ASSERT(i < expected_, "parallax::rl::AuxSchedule::add: more frames than begin() announced");
        std::copy_n(left, pixels * 3, left_.data() + i * pixels * 3);
        if (right) std::copy_n(right, pixels * 3, right_.data() + i * pixels * 3);
        has_right_[i] = right != nullptr;
        std::copy_n(depth, pixels, depth_.data() + i * pixels);
        published_.store(i + 1, std::memory_order_release);
        published_.notify_one();
    }

    // Async: waits until every announced frame is trained on, then gives the policy's extractor the
    // shadow's weights. Rethrows what the worker threw. Sync: nothing to do.
    void finish()
    {
        if (!worker_.joinable()) return;
        const auto t0 = std::chrono::steady_clock::now();
        worker_.join();
        wait_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
        PARALLAX_ASSERT(published_.load() == expected_, "parallax::rl::AuxSchedule::finish: fewer frames arrived than begin() announced");
        copy_weights(*shadow_, policy_);
    }

    // After a checkpoint was loaded into the policy's extractor: the shadow starts from it too.
    void after_load()
    {
        if (async_) copy_weights(policy_, *shadow_);
    }

    AuxTrainer<Extractor>& trainer() noexcept { return *trainer_; }
    double take_mean_loss() { return trainer_->take_mean_loss(); }
    // Seconds spent training (on whichever thread) and seconds the caller waited in finish(), since the last call.
    std::pair<double, double> take_times()
    {
        return {std::exchange(busy_, 0.0), std::exchange(wait_, 0.0)};
    }

    template <class F>
    void visit_state(F&& f)
    {
        PARALLAX_ASSERT(!worker_.joinable(), "parallax::rl::AuxSchedule::visit_state: call finish() first");
        trainer_->visit_state(f);
    }

private:
    void work()
    {
        try {
            for (std::size_t i = 0; i < expected_; ++i) {
                std::size_t p = published_.load(std::memory_order_acquire);
                while (p <= i) {
                    published_.wait(p, std::memory_order_acquire);
                    p = published_.load(std::memory_order_acquire);
                }
                if (cancel_.load()) return;
                const auto t0 = std::chrono::steady_clock::now();
                trainer_->add(left_.data() + i * pixels * 3, has_right_[i] ? right_.data() + i * pixels * 3 : nullptr,
                              depth_.data() + i * pixels);
                trainer_->step();
                busy_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            }
        } catch (...) {
            error_ = std::current_exception();
        }
    }

    Extractor& policy_;
    bool async_;
    std::unique_ptr<ThreadPool> pool_;    // async: the trainer's threads
    std::unique_ptr<Extractor> shadow_;   // async: the copy the trainer updates
    std::optional<AuxTrainer<Extractor>> trainer_;
    std::thread worker_;
    std::vector<std::uint8_t> left_, right_;  // (frames, H, W, 3) of the current rollout
    std::vector<float> depth_;                 // (frames, H, W)
    std::vector<unsigned char> has_right_;
    std::size_t expected_ = 0;
    std::atomic<std::size_t> published_{0};
    std::atomic<bool> cancel_{false};
    std::exception_ptr error_;
    double busy_ = 0, wait_ = 0;
};

}  // namespace parallax::rl
